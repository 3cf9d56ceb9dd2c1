"""Shared by every test folder: tests/ itself is on the import path (pytest puts a conftest's
folder there), so a test imports its shared helpers as ``helpers.paths``, ``helpers.configs``,
``helpers.physics`` and ``helpers.reports`` from any sub-folder. The folders mirror the packages:
core/, dem/, experiments/, surrogate_cal/."""
