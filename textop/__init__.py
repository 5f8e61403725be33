"""textop: real-time text-driven whole-body control for the Unitree G1."""

__version__ = "0.1.0"
