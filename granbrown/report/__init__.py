"""Figures and Markdown reports of results folders (they need the theory, so they live in the package)."""
from .markdown import comparison_rows, engine_rows, result_notes, scene_figures, series_rows, write_report

__all__ = ["comparison_rows", "engine_rows", "result_notes", "scene_figures", "series_rows", "write_report"]
