"""unitree_hg packing, the robot's CRC-32 and the motor-slot mapping (no DDS needed)."""

import struct

import numpy as np
import pytest

from textop.robot import JOINT_NAMES, NUM_DOF
from textop.runtime.unitree.messages import (
    LOWCMD_DTYPE,
    LOWSTATE_DTYPE,
    MOTOR_SLOT,
    MOTOR_SLOT_NAMES,
    NUM_MOTOR_SLOTS,
    crc32_mpeg2,
    crc32_words,
    crc_ok,
    fill_lowcmd,
    lowcmd_joint_arrays,
    message_crc,
    new_lowcmd,
    new_lowstate,
    seal,
)  # fmt: skip


def reference_crc(words):
    """The algorithm as publicly described: per 32-bit word, MSB first; shift, xor 0x04C11DB7 on carry,
    xor again if the data bit is set; register starts at 0xFFFFFFFF; no reflection, no final xor."""
    poly, crc = 0x04C11DB7, 0xFFFFFFFF
    for w in words:
        for bit in range(31, -1, -1):
            carry = crc & 0x80000000
            crc = (crc << 1) & 0xFFFFFFFF
            if carry:
                crc ^= poly
            if (w >> bit) & 1:
                crc ^= poly
    return crc


def test_crc_check_value():
    # CRC-32/MPEG-2 catalogue check value for the ASCII string "123456789"
    assert crc32_mpeg2(b"123456789") == 0x0376E6E7
    assert crc32_mpeg2(b"") == 0xFFFFFFFF


def test_word_crc_matches_reference_algorithm():
    rng = np.random.default_rng(1)
    for n in (1, 2, 7, 250):
        w = rng.integers(0, 2**32, n, dtype=np.uint64).astype(np.uint32)
        assert crc32_words(w) == reference_crc(w.tolist())
    # A fixed vector: words 0x31323334, 0x35363738 are "12345678" when fed MSB first.
    assert crc32_words([0x31323334, 0x35363738]) == crc32_mpeg2(b"12345678") == reference_crc([0x31323334, 0x35363738])


def test_layout_matches_c_struct():
    assert LOWCMD_DTYPE.itemsize == 1004 and LOWSTATE_DTYPE.itemsize == 2092
    # Same bytes as packing the C struct field by field ('<2B2x' + 35 x 'B3x5fI' + '4I' + 'I').
    a = new_lowcmd()
    fill_lowcmd(a, np.linspace(-1, 1, NUM_DOF), np.full(NUM_DOF, 40.0), np.full(NUM_DOF, 2.0), mode_machine=5)
    vals = [int(a["mode_pr"]), int(a["mode_machine"])]
    for m in a["motor_cmd"]:
        vals += [int(m["mode"]), *(float(m[k]) for k in ("q", "dq", "tau", "kp", "kd")), int(m["reserve"])]
    vals += a["reserve"].tolist() + [int(a["crc"])]
    assert struct.pack("<2B2x" + "B3x5fI" * 35 + "4I" + "I", *vals) == a.tobytes()


def test_seal_roundtrip_and_corruption():
    a = new_lowcmd()
    fill_lowcmd(a, np.zeros(NUM_DOF), np.ones(NUM_DOF), np.ones(NUM_DOF), mode_machine=5)
    assert crc_ok(a)
    assert int(a["crc"]) == reference_crc(np.frombuffer(a.tobytes(), "<u4")[:-1].tolist())
    b = a.copy()
    b["motor_cmd"]["q"][3] += 1e-3
    assert not crc_ok(b)
    seal(b)
    assert crc_ok(b) and b["crc"] != a["crc"]
    b["mode_machine"] = 4  # the handshake byte is covered too
    assert not crc_ok(b)
    s = new_lowstate()
    s["motor_state"]["q"][:NUM_DOF] = 0.3
    seal(s)
    assert crc_ok(s) and message_crc(s) == reference_crc(np.frombuffer(s.tobytes(), "<u4")[:-1].tolist())


def test_motor_slot_mapping():
    assert len(MOTOR_SLOT_NAMES) == NUM_MOTOR_SLOTS == 35
    assert [MOTOR_SLOT_NAMES[i] for i in MOTOR_SLOT] == list(JOINT_NAMES)
    assert sorted(MOTOR_SLOT.tolist()) == list(range(29))  # slots 29..34 unused on the 29-DoF G1
    assert MOTOR_SLOT_NAMES[12] == "waist_yaw_joint" and MOTOR_SLOT_NAMES[22] == "right_shoulder_pitch_joint"


def test_fill_and_read_back_joint_arrays():
    rng = np.random.default_rng(2)
    q, kp, kd, dq, tau = (rng.standard_normal(NUM_DOF) for _ in range(5))
    kp, kd = np.abs(kp) * 50, np.abs(kd)
    a = fill_lowcmd(new_lowcmd(), q, kp, kd, dq, tau, mode_machine=5)
    j = lowcmd_joint_arrays(a)
    for k, v in dict(q=q, kp=kp, kd=kd, dq=dq, tau=tau).items():
        np.testing.assert_allclose(j[k], v, rtol=1e-6, atol=1e-6)  # float32 on the wire
    assert j["enabled"].all()
    assert np.all(a["motor_cmd"]["mode"][29:] == 0) and np.all(a["motor_cmd"]["kp"][29:] == 0)
    a["motor_cmd"]["mode"][MOTOR_SLOT[4]] = 0  # a disabled motor exerts nothing
    j = lowcmd_joint_arrays(a)
    assert j["kp"][4] == j["kd"][4] == j["tau"][4] == 0.0


def test_idl_import_error_is_clear(monkeypatch):
    import builtins
    import sys

    real_import = builtins.__import__

    def fake(name, *a, **k):
        if name.startswith("cyclonedds"):
            raise ImportError("no cyclonedds")
        return real_import(name, *a, **k)

    monkeypatch.setattr(builtins, "__import__", fake)
    monkeypatch.delitem(sys.modules, "textop.runtime.unitree.idl", raising=False)
    with pytest.raises(ImportError, match="scripts/setup-robot"):
        import textop.runtime.unitree.idl  # noqa: F401


def test_cdr_codec_roundtrip_and_zero_padding():
    from textop.runtime.unitree.messages import (
        LOWCMD_CDR_SIZE,
        LOWSTATE_CDR_SIZE,
        CdrFormatError,
        lowcmd_from_cdr,
        lowcmd_to_cdr,
        lowstate_from_cdr,
        lowstate_to_cdr,
    )  # fmt: skip

    rng = np.random.default_rng(3)
    a = fill_lowcmd(new_lowcmd(), rng.standard_normal(NUM_DOF), np.full(NUM_DOF, 40.0), np.ones(NUM_DOF),
                    mode_machine=5)  # fmt: skip
    wire = lowcmd_to_cdr(a)
    assert len(wire) == 4 + LOWCMD_CDR_SIZE and wire[4:7] == bytes([0, 5, 1])  # mode_pr, mode_machine, motor0.mode
    b = lowcmd_from_cdr(wire)
    assert b.tobytes() == a.tobytes() and crc_ok(b)
    s = new_lowstate()
    s["mode_machine"], s["tick"] = 5, 12345
    s["motor_state"]["mode"] = 1
    s["motor_state"]["q"] = rng.standard_normal(NUM_MOTOR_SLOTS)
    s["imu_state"]["temperature"] = -3  # 0xFFFD: its high byte sits where motor 0's C padding would be
    seal(s)
    wire = lowstate_to_cdr(s)
    assert len(wire) == 4 + LOWSTATE_CDR_SIZE
    t = lowstate_from_cdr(wire)
    assert t.tobytes() == s.tobytes() and crc_ok(t)
    with pytest.raises(CdrFormatError):
        lowcmd_from_cdr(b"\x00\x00\x00\x00" + wire[4:1004])  # big-endian header
    with pytest.raises(CdrFormatError):
        lowstate_from_cdr(wire[:100])
