"""surrogate-cal: calibrate DEM contact parameters of granular materials against lab tests."""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("surrogate-cal")
except PackageNotFoundError:  # running from a source checkout that is not installed
    __version__ = "0.1.0"
