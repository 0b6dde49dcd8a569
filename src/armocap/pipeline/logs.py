"""Logging for pipeline steps: one log file per job, plus the terminal.

Scripts wrap their work in :func:`step_log`; an error is written to the log (with the trial,
file and field it names) and the job fails with a non-zero exit, so Snakemake removes its
outputs.  An :class:`~armocap.errors.ArmocapError` (bad input or config: the message says what
to do) ends the job with that one line in its log and no traceback, the console showing the
log's tail once; with ``ARMOCAP_TRACEBACK=1`` in the environment (``snakemake --verbose`` sets
it) it is re-raised, traceback and all.  Any other exception is a defect and keeps its
traceback always.
"""

from __future__ import annotations

import contextlib
import logging
import os
import sys
import time
from collections.abc import Iterator
from pathlib import Path

from armocap.errors import ArmocapError

LOGGER_NAME = "armocap"

TRACEBACK_ENV = "ARMOCAP_TRACEBACK"
"""An environment variable: set (to anything but '' or '0'), an input error's traceback is
printed too (the Snakefile sets it for ``snakemake --verbose``)."""


def tracebacks_wanted() -> bool:
    """Whether an input error should be re-raised with its traceback (:data:`TRACEBACK_ENV`)."""
    return os.environ.get(TRACEBACK_ENV, "") not in ("", "0")


@contextlib.contextmanager
def step_log(log_path: str | os.PathLike[str] | None, step: str) -> Iterator[logging.Logger]:
    """Configure the ``armocap`` logger for one step: everything to ``log_path``, warnings and errors
    also to stderr (everything, when there is no log file)."""
    logger = logging.getLogger(LOGGER_NAME)
    logger.setLevel(logging.INFO)
    for h in list(logger.handlers):
        logger.removeHandler(h)
        h.close()
    fmt = logging.Formatter("%(asctime)s %(levelname)s %(message)s", "%Y-%m-%d %H:%M:%S")
    terminal = logging.StreamHandler(sys.stderr)
    # with a log file, the terminal gets warnings and errors only: the console shows one line
    # per job, and a failed job's log tail (docs/pipeline.md#the-console)
    terminal.setLevel(logging.INFO if log_path is None else logging.WARNING)
    handlers: list[logging.Handler] = [terminal]
    if log_path is not None:
        Path(log_path).parent.mkdir(parents=True, exist_ok=True)
        handlers.append(logging.FileHandler(log_path, mode="w"))
    for h in handlers:
        h.setFormatter(fmt)
        logger.addHandler(h)
    logger.propagate = False
    start = time.perf_counter()
    logger.info("%s: start", step)
    try:
        yield logger
    except ArmocapError as exc:
        if log_path is not None and not tracebacks_wanted():
            # the log file alone: the console shows a failed job's log tail, so the line once
            logger.removeHandler(terminal)
        logger.error("%s failed: %s: %s", step, type(exc).__name__, exc)
        if tracebacks_wanted():
            raise
        raise SystemExit(1) from None
    except Exception as exc:
        logger.error("%s failed: %s: %s", step, type(exc).__name__, exc)
        raise
    else:
        logger.info("%s: done in %.2f s", step, time.perf_counter() - start)
    finally:
        for h in list(logger.handlers):
            logger.removeHandler(h)
            h.close()
