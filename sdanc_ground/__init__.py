"""sdanc-ground: ground analysis for spin-stabilised spacecraft under the Galileo SDANC."""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("sdanc-ground")
except PackageNotFoundError:  # running from a source tree that was never installed
    __version__ = "0.0.0+unknown"
