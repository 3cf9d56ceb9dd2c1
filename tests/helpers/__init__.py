"""Helpers the tests share: paths, configs and runners, physics set-ups, report checks."""
