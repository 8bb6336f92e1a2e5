"""How the classifier's threads share the machine with the labels: one BLAS thread, and a
retraining worker that runs at a lower priority than the labelling."""

from __future__ import annotations

import os
import threading

#: How much lower the retraining worker (and the fitting threads it starts) runs than the
#: labels: its fits use both cores when they are free and give them up at once to a label.
RETRAIN_NICE = 10


def one_blas_thread() -> None:
    """Limit the process's BLAS to one thread. A classifier's matrices are small (hundreds
    of rows): a second OpenBLAS thread saves nothing, and after each call it spins, so it
    took a core from the labels and from the fitting threads (a retraining with 1,000
    corrections cost 80 ms more CPU with two BLAS threads than with one, docs/corrections.md).
    The SVM fits run on their own threads instead (core.recognition.svm.FIT_THREADS)."""
    from threadpoolctl import threadpool_limits

    threadpool_limits(1, user_api='blas')


def lower_thread_priority() -> None:
    """Raise the calling thread's nice value by RETRAIN_NICE (Linux: per thread, and
    threads it starts inherit it). Elsewhere, or if refused, the thread keeps its
    priority."""
    try:
        tid = threading.get_native_id()
        now = os.getpriority(os.PRIO_PROCESS, tid)
        os.setpriority(os.PRIO_PROCESS, tid, min(19, now + RETRAIN_NICE))
    except (AttributeError, OSError):
        pass
