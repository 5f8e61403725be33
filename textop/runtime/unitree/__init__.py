"""Unitree G1 low-level link over DDS: unitree_hg message layouts and CRC (``messages``, no DDS
needed), cyclonedds IDL types (``idl``), the real-robot backend (``g1.UnitreeG1Backend``) and the
MuJoCo sim bridge that speaks the same messages (``sim_bridge.G1SimBridge``).

Importing this package never needs cyclonedds; constructing a backend or bridge does (it raises an
ImportError that says to run ``scripts/setup-robot``).
"""

from textop.runtime.unitree.g1 import G1Config, UnitreeG1Backend  # noqa: F401
from textop.runtime.unitree.sim_bridge import BridgeConfig, G1SimBridge  # noqa: F401
