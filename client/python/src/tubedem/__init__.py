"""Python client of the tube-dem job service (dem-server): submit runs and
campaigns, follow them, read histories, tables and statistics as lists of dicts or
pandas DataFrames, and download result files. Standard library only; pandas is
optional (the ``frame=True`` variants)."""

from .client import ApiError, Client, ServerUnreachable, stats_rows

__all__ = ["ApiError", "Client", "ServerUnreachable", "stats_rows"]
__version__ = "0.1.0"
