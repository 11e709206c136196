"""Generated verification report (Markdown + PNG + JSON/npz).  See :func:`build_report`."""
from .build import build_report

__all__ = ["build_report"]
