"""The G1's low-level messages (unitree_hg ``LowCmd_`` / ``LowState_``) as numpy structured arrays in
the robot's C memory layout, the CRC-32 the robot checks, and the motor-slot <-> joint mapping.

No DDS here: this module works without cyclonedds, so the byte layout, checksum and mapping are
testable everywhere. ``textop.runtime.unitree.idl`` converts these arrays to and from DDS samples.

CRC: the robot drops any ``LowCmd_`` whose ``crc`` field does not match a CRC-32 over the message's
C struct (4-byte aligned, little-endian, zeroed padding), taken as 32-bit words with the crc word
itself left out. Per word, bits are fed most-significant first into a shift register initialised to
0xFFFFFFFF with polynomial 0x04C11DB7, no reflection and no final xor — i.e. CRC-32/MPEG-2 over the
words written big-endian.
"""

from __future__ import annotations

import zlib

import numpy as np

from textop.errors import TextopError
from textop.robot import JOINT_NAMES

NUM_MOTOR_SLOTS = 35  # unitree_hg messages carry 35 motor slots; the 29-DoF G1 uses the first 29

# The G1's motor array order (unitree_hg, 29 DoF, ankles/waist in PR mode) is the MJCF joint order;
# the 6 slots after it are unused. Kept as its own table so a different robot order is one edit.
MOTOR_SLOT_NAMES: tuple[str, ...] = JOINT_NAMES + ("",) * 6

# JOINT_NAMES index -> motor slot (so slot_array[MOTOR_SLOT] is in JOINT_NAMES order).
MOTOR_SLOT = np.array([MOTOR_SLOT_NAMES.index(n) for n in JOINT_NAMES], dtype=np.int64)

MODE_PR = 0  # ankle/waist commands are joint (pitch/roll) angles, as in JOINT_NAMES
MODE_AB = 1  # ...or the two parallel motors directly (not used by textop)
MOTOR_ENABLE = 1  # motor_cmd[i].mode: 1 = servo on, 0 = off

TOPIC_LOWCMD = "rt/lowcmd"
TOPIC_LOWSTATE = "rt/lowstate"

MOTOR_CMD_DTYPE = np.dtype(
    [("mode", "u1"), ("_pad", "V3"), ("q", "<f4"), ("dq", "<f4"), ("tau", "<f4"), ("kp", "<f4"), ("kd", "<f4"),
     ("reserve", "<u4")]
)  # fmt: skip
LOWCMD_DTYPE = np.dtype(
    [("mode_pr", "u1"), ("mode_machine", "u1"), ("_pad", "V2"), ("motor_cmd", MOTOR_CMD_DTYPE, (NUM_MOTOR_SLOTS,)),
     ("reserve", "<u4", (4,)), ("crc", "<u4")]
)  # fmt: skip
IMU_STATE_DTYPE = np.dtype(
    [("quaternion", "<f4", (4,)), ("gyroscope", "<f4", (3,)), ("accelerometer", "<f4", (3,)), ("rpy", "<f4", (3,)),
     ("temperature", "<i2"), ("_pad", "V2")]
)  # fmt: skip
MOTOR_STATE_DTYPE = np.dtype(
    [("mode", "u1"), ("_pad", "V3"), ("q", "<f4"), ("dq", "<f4"), ("ddq", "<f4"), ("tau_est", "<f4"),
     ("temperature", "<i2", (2,)), ("vol", "<f4"), ("sensor", "<u4", (2,)), ("motorstate", "<u4"),
     ("reserve", "<u4", (4,))]
)  # fmt: skip
LOWSTATE_DTYPE = np.dtype(
    [("version", "<u4", (2,)), ("mode_pr", "u1"), ("mode_machine", "u1"), ("_pad", "V2"), ("tick", "<u4"),
     ("imu_state", IMU_STATE_DTYPE), ("motor_state", MOTOR_STATE_DTYPE, (NUM_MOTOR_SLOTS,)),
     ("wireless_remote", "u1", (40,)), ("reserve", "<u4", (4,)), ("crc", "<u4")]
)  # fmt: skip
assert MOTOR_CMD_DTYPE.itemsize == 28 and LOWCMD_DTYPE.itemsize == 1004
assert MOTOR_STATE_DTYPE.itemsize == 56 and LOWSTATE_DTYPE.itemsize == 2092


def new_lowcmd() -> np.ndarray:
    """A zeroed LowCmd_ (0-d structured array; padding stays zero, as the checksum assumes)."""
    return np.zeros((), dtype=LOWCMD_DTYPE)


def new_lowstate() -> np.ndarray:
    return np.zeros((), dtype=LOWSTATE_DTYPE)


# --- CRC ----------------------------------------------------------------------------------------
_BITREV8 = bytes(int(f"{i:08b}"[::-1], 2) for i in range(256))


def _bitrev32(x: int) -> int:
    return int(f"{x:032b}"[::-1], 2)


def crc32_mpeg2(data: bytes) -> int:
    """CRC-32/MPEG-2 (poly 0x04C11DB7, init 0xFFFFFFFF, MSB first, no xor-out) of a byte string.

    Computed with zlib's reflected CRC-32 on bit-reversed bytes (same register, mirrored), which
    keeps it in C: ~µs for a 1 kB command instead of ~ms for a Python bit loop at 500 Hz.
    """
    raw = zlib.crc32(data.translate(_BITREV8)) ^ 0xFFFFFFFF
    return _bitrev32(raw)


def crc32_words(words: np.ndarray) -> int:
    """The robot's checksum over 32-bit words (each word fed MSB first)."""
    return crc32_mpeg2(np.asarray(words, dtype=np.uint32).astype(">u4").tobytes())


def message_crc(msg: np.ndarray) -> int:
    """Checksum of a LowCmd_/LowState_ structured array: all of its words except the last (crc)."""
    buf = np.frombuffer(msg.tobytes(), dtype="<u4")
    return crc32_words(buf[:-1])


def seal(msg: np.ndarray) -> np.ndarray:
    """Fill ``crc`` in place and return the message."""
    msg["crc"] = message_crc(msg)
    return msg


def crc_ok(msg: np.ndarray) -> bool:
    return int(msg["crc"]) == message_crc(msg)


# --- joint arrays <-> messages ------------------------------------------------------------------
def fill_lowcmd(
    msg: np.ndarray,
    q: np.ndarray,
    kp: np.ndarray,
    kd: np.ndarray,
    dq: np.ndarray | None = None,
    tau: np.ndarray | None = None,
    mode_machine: int = 0,
    mode_pr: int = MODE_PR,
) -> np.ndarray:
    """Write 29 JOINT_NAMES-ordered targets into their motor slots (servo on) and seal the CRC.

    Unused slots are left off (mode 0, zero gains).
    """
    mc = msg["motor_cmd"]
    mc[...] = np.zeros((), dtype=MOTOR_CMD_DTYPE)
    msg["mode_pr"] = mode_pr
    msg["mode_machine"] = mode_machine
    mc["mode"][MOTOR_SLOT] = MOTOR_ENABLE
    mc["q"][MOTOR_SLOT] = q
    mc["kp"][MOTOR_SLOT] = kp
    mc["kd"][MOTOR_SLOT] = kd
    if dq is not None:
        mc["dq"][MOTOR_SLOT] = dq
    if tau is not None:
        mc["tau"][MOTOR_SLOT] = tau
    return seal(msg)


def lowcmd_joint_arrays(msg: np.ndarray) -> dict[str, np.ndarray]:
    """Per-joint (JOINT_NAMES order) command arrays of a LowCmd_; disabled motors get zero gains/torque."""
    mc = msg["motor_cmd"][MOTOR_SLOT]
    on = mc["mode"] != 0
    out = {k: np.where(on, mc[k].astype(np.float64), 0.0) for k in ("kp", "kd", "tau", "dq")}
    out["q"] = mc["q"].astype(np.float64)
    out["enabled"] = on
    return out


# --- CDR (the DDS wire form) without Python objects -----------------------------------------------
# Both messages are "final" structs of primitives, so XCDR1 little-endian is their C layout minus the
# padding that CDR does not need: a struct's first uint8 may pack right after the previous field. The
# only differences are motor 0's ``mode`` byte (CDR offset 2 in LowCmd_, 70 in LowState_) and the
# IMU/LowState_ tail. Encoding with numpy views is ~50x faster than the IDL object path
# (~0.6 ms per LowState_), which matters at the robot's 500 Hz on a shared CPU.
CDR_LE_HEADER = b"\x00\x01\x00\x00"
LOWCMD_CDR_SIZE = 1000  # payload bytes after the 4-byte encapsulation header
LOWSTATE_CDR_SIZE = 2088


def lowcmd_to_cdr(a: np.ndarray) -> bytes:
    p = bytearray(LOWCMD_CDR_SIZE)
    np.ndarray(NUM_MOTOR_SLOTS, MOTOR_CMD_DTYPE, p, 0)[...] = a["motor_cmd"]
    p[0], p[1], p[2], p[3] = int(a["mode_pr"]), int(a["mode_machine"]), int(a["motor_cmd"]["mode"][0]), 0
    np.ndarray(4, "<u4", p, 980)[...] = a["reserve"]
    np.ndarray(1, "<u4", p, 996)[0] = a["crc"]
    return CDR_LE_HEADER + bytes(p)


def lowcmd_from_cdr(buf: bytes) -> np.ndarray:
    _check_cdr(buf, LOWCMD_CDR_SIZE, "LowCmd_")
    p = memoryview(buf)[4:]
    a = new_lowcmd()
    a["motor_cmd"] = np.frombuffer(p, MOTOR_CMD_DTYPE, NUM_MOTOR_SLOTS, 0)
    a["motor_cmd"]["mode"][0] = p[2]
    a["motor_cmd"]["_pad"][0] = b"\0\0\0"  # those bytes were mode_machine/mode: the C struct pads with zeros
    a["mode_pr"], a["mode_machine"] = p[0], p[1]
    a["reserve"] = np.frombuffer(p, "<u4", 4, 980)
    a["crc"] = np.frombuffer(p, "<u4", 1, 996)[0]
    return a


_IMU_CDR = (("quaternion", 16, 4), ("gyroscope", 32, 3), ("accelerometer", 44, 3), ("rpy", 56, 3))


def lowstate_to_cdr(a: np.ndarray) -> bytes:
    p = bytearray(LOWSTATE_CDR_SIZE)
    np.ndarray(NUM_MOTOR_SLOTS, MOTOR_STATE_DTYPE, p, 68)[...] = a["motor_state"]
    np.ndarray(2, "<u4", p, 0)[...] = a["version"]
    p[8], p[9] = int(a["mode_pr"]), int(a["mode_machine"])
    np.ndarray(1, "<u4", p, 12)[0] = a["tick"]
    imu = a["imu_state"]
    for name, off, n in _IMU_CDR:
        np.ndarray(n, "<f4", p, off)[...] = imu[name]
    np.ndarray(1, "<i2", p, 68)[0] = imu["temperature"]
    p[70], p[71] = int(a["motor_state"]["mode"][0]), 0
    np.ndarray(40, "u1", p, 2028)[...] = a["wireless_remote"]
    np.ndarray(4, "<u4", p, 2068)[...] = a["reserve"]
    np.ndarray(1, "<u4", p, 2084)[0] = a["crc"]
    return CDR_LE_HEADER + bytes(p)


def lowstate_from_cdr(buf: bytes) -> np.ndarray:
    _check_cdr(buf, LOWSTATE_CDR_SIZE, "LowState_")
    p = memoryview(buf)[4:]
    a = new_lowstate()
    a["motor_state"] = np.frombuffer(p, MOTOR_STATE_DTYPE, NUM_MOTOR_SLOTS, 68)
    a["motor_state"]["mode"][0] = p[70]
    a["motor_state"]["_pad"][0] = b"\0\0\0"
    a["version"] = np.frombuffer(p, "<u4", 2, 0)
    a["mode_pr"], a["mode_machine"] = p[8], p[9]
    a["tick"] = np.frombuffer(p, "<u4", 1, 12)[0]
    imu = a["imu_state"]
    for name, off, n in _IMU_CDR:
        imu[name] = np.frombuffer(p, "<f4", n, off)
    imu["temperature"] = np.frombuffer(p, "<i2", 1, 68)[0]
    a["wireless_remote"] = np.frombuffer(p, "u1", 40, 2028)
    a["reserve"] = np.frombuffer(p, "<u4", 4, 2068)
    a["crc"] = np.frombuffer(p, "<u4", 1, 2084)[0]
    return a


class CdrFormatError(TextopError, ValueError):
    pass


def _check_cdr(buf: bytes, size: int, what: str) -> None:
    if bytes(buf[:4]) != CDR_LE_HEADER or len(buf) < 4 + size:
        raise CdrFormatError(f"{what}: expected little-endian XCDR1 of {4 + size} bytes, got header "
                             f"{bytes(buf[:4]).hex()} and {len(buf)} bytes")  # fmt: skip
