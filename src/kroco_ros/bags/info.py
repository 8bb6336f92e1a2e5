"""`kroco bag info`: what a recording holds, as a readable table."""

from __future__ import annotations

from datetime import UTC, datetime

from .reader import BagInfo


def format_info(info: BagInfo) -> str:
    """Path, storage, duration, start/end, size and a topic | type | count | rate table."""

    def when(ns: int) -> str:
        return (
            datetime.fromtimestamp(ns * 1e-9, tz=UTC).strftime('%Y-%m-%d %H:%M:%S.%f')[:-3] + ' UTC'
        )

    lines = [
        f'bag:          {info.path}',
        f'storage:      {info.storage}, compression {info.compression}, {_size(info.size_bytes)}',
        f'status:       {"UNFINISHED (recorder stopped without closing; read to the last chunk)" if info.unfinished else "complete"}',
        f'duration:     {info.duration_s:.3f} s',
    ]
    if info.message_count:
        lines += [
            f'start:        {when(info.start_ns)}  ({info.start_ns * 1e-9:.3f} s)',
            f'end:          {when(info.end_ns)}  ({info.end_ns * 1e-9:.3f} s)',
        ]
    lines.append(f'messages:     {info.message_count}')
    rows = [('topic', 'type', 'count', 'rate')]
    for t in sorted(info.topics, key=lambda t: t.name):
        rate = (
            f'{(t.count - 1) / info.duration_s:.1f} Hz'
            if info.duration_s > 0 and t.count > 1
            else '-'
        )
        rows.append((t.name, t.msgtype, str(t.count), rate))
    widths = [max(len(r[i]) for r in rows) for i in range(4)]
    lines.append('')
    for k, r in enumerate(rows):
        lines.append(
            '  '.join(
                (r[i].ljust(widths[i]) if i < 2 else r[i].rjust(widths[i])) for i in range(4)
            ).rstrip()
        )
        if k == 0:
            lines.append('  '.join('-' * w for w in widths))
    return '\n'.join(lines)


def _size(n: float) -> str:
    for unit in ('B', 'KiB', 'MiB', 'GiB'):
        if n < 1024 or unit == 'GiB':
            return f'{n:.0f} {unit}' if unit == 'B' else f'{n:.1f} {unit}'
        n /= 1024
    return f'{n} B'
