"""What a benchmark prints about the machine it ran on: its figures mean little without it
(the shared 2-core machines here are not all alike: an Intel Xeon one day, an AMD EPYC
another, about twice as slow for the label path)."""

from __future__ import annotations

import os
import platform


def describe() -> str:
    """CPU model, cores and the 1-minute load average, read now."""
    model = platform.processor() or platform.machine()
    try:
        with open('/proc/cpuinfo') as f:
            for line in f:
                if line.startswith('model name'):
                    model = line.split(':', 1)[1].strip()
                    break
    except OSError:
        pass
    return f'{model}, {os.cpu_count()} cores, load average {os.getloadavg()[0]:.2f}'
