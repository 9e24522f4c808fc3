"""The episode viewer: a trial's trace (JSON lines), its HTML page and its GIF (docs/viewer.md).

Imports only conveyor, episode and (through the CLI's caller) allocators.
"""

from .html import page, parting_step, write_html
from .trace import (
    EVENTS,
    TEAM_EVENTS,
    RootRecorder,
    TraceFormatError,
    Trial,
    read_trace,
    record_trial,
    trial_from_record,
    write_trace,
)

__all__ = [
    "EVENTS",
    "TEAM_EVENTS",
    "RootRecorder",
    "TraceFormatError",
    "Trial",
    "page",
    "parting_step",
    "read_trace",
    "record_trial",
    "trial_from_record",
    "write_html",
    "write_trace",
]
