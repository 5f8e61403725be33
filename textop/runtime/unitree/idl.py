"""unitree_hg DDS message types (cyclonedds Python IDL) and conversion to/from our packed arrays.

Type names and field order/types match the robot's IDL (``unitree_hg::msg::dds_::LowCmd_`` etc.,
final extensibility), so samples interoperate with the G1's C++ side. Importing this module needs
the optional cyclonedds binding: run ``scripts/setup-robot``.
"""

# (no "from __future__ import annotations": cyclonedds resolves field types from live annotations)

from dataclasses import dataclass

import numpy as np

from textop.runtime.unitree.messages import NUM_MOTOR_SLOTS, new_lowcmd, new_lowstate

try:
    import cyclonedds.idl as idl
    import cyclonedds.idl.annotations as annotate
    import cyclonedds.idl.types as t
except ImportError as e:  # pragma: no cover - depends on the environment
    raise ImportError(
        "The Unitree G1 link needs the cyclonedds 0.10.2 Python binding built against Cyclone DDS "
        "0.10.x; run scripts/setup-robot (installs cyclonedds-dev and builds the binding)."
    ) from e


@dataclass
@annotate.final
@annotate.autoid("sequential")
class MotorCmd_(idl.IdlStruct, typename="unitree_hg.msg.dds_.MotorCmd_"):
    mode: t.uint8
    q: t.float32
    dq: t.float32
    tau: t.float32
    kp: t.float32
    kd: t.float32
    reserve: t.uint32


@dataclass
@annotate.final
@annotate.autoid("sequential")
class LowCmd_(idl.IdlStruct, typename="unitree_hg.msg.dds_.LowCmd_"):
    mode_pr: t.uint8
    mode_machine: t.uint8
    motor_cmd: t.array[MotorCmd_, NUM_MOTOR_SLOTS]
    reserve: t.array[t.uint32, 4]
    crc: t.uint32


@dataclass
@annotate.final
@annotate.autoid("sequential")
class IMUState_(idl.IdlStruct, typename="unitree_hg.msg.dds_.IMUState_"):
    quaternion: t.array[t.float32, 4]  # w, x, y, z
    gyroscope: t.array[t.float32, 3]  # rad/s, IMU frame
    accelerometer: t.array[t.float32, 3]  # m/s^2, IMU frame
    rpy: t.array[t.float32, 3]  # rad
    temperature: t.int16


@dataclass
@annotate.final
@annotate.autoid("sequential")
class MotorState_(idl.IdlStruct, typename="unitree_hg.msg.dds_.MotorState_"):
    mode: t.uint8
    q: t.float32
    dq: t.float32
    ddq: t.float32
    tau_est: t.float32
    temperature: t.array[t.int16, 2]
    vol: t.float32
    sensor: t.array[t.uint32, 2]
    motorstate: t.uint32
    reserve: t.array[t.uint32, 4]


@dataclass
@annotate.final
@annotate.autoid("sequential")
class LowState_(idl.IdlStruct, typename="unitree_hg.msg.dds_.LowState_"):
    version: t.array[t.uint32, 2]
    mode_pr: t.uint8
    mode_machine: t.uint8
    tick: t.uint32
    imu_state: IMUState_
    motor_state: t.array[MotorState_, NUM_MOTOR_SLOTS]
    wireless_remote: t.array[t.uint8, 40]
    reserve: t.array[t.uint32, 4]
    crc: t.uint32


_CMD_FIELDS = ("mode", "q", "dq", "tau", "kp", "kd", "reserve")
_STATE_SCALARS = ("mode", "q", "dq", "ddq", "tau_est", "vol", "motorstate")


def lowcmd_to_idl(a: np.ndarray) -> LowCmd_:
    mc = a["motor_cmd"]
    cols = [mc[k].tolist() for k in _CMD_FIELDS]
    motors = [MotorCmd_(*row) for row in zip(*cols, strict=True)]
    return LowCmd_(int(a["mode_pr"]), int(a["mode_machine"]), motors, a["reserve"].tolist(), int(a["crc"]))


def lowcmd_from_idl(msg: LowCmd_) -> np.ndarray:
    a = new_lowcmd()
    a["mode_pr"], a["mode_machine"], a["crc"] = msg.mode_pr, msg.mode_machine, msg.crc
    a["reserve"] = msg.reserve
    mc = a["motor_cmd"]
    for k in _CMD_FIELDS:
        mc[k] = [getattr(m, k) for m in msg.motor_cmd]
    return a


def lowstate_to_idl(a: np.ndarray) -> LowState_:
    imu = a["imu_state"]
    ms = a["motor_state"]
    cols = {k: ms[k].tolist() for k in _STATE_SCALARS}
    temp, sensor, reserve = ms["temperature"].tolist(), ms["sensor"].tolist(), ms["reserve"].tolist()
    motors = [
        MotorState_(cols["mode"][i], cols["q"][i], cols["dq"][i], cols["ddq"][i], cols["tau_est"][i], temp[i],
                    cols["vol"][i], sensor[i], cols["motorstate"][i], reserve[i])
        for i in range(NUM_MOTOR_SLOTS)
    ]  # fmt: skip
    return LowState_(
        a["version"].tolist(), int(a["mode_pr"]), int(a["mode_machine"]), int(a["tick"]),
        IMUState_(imu["quaternion"].tolist(), imu["gyroscope"].tolist(), imu["accelerometer"].tolist(),
                  imu["rpy"].tolist(), int(imu["temperature"])),
        motors, a["wireless_remote"].tolist(), a["reserve"].tolist(), int(a["crc"]),
    )  # fmt: skip


def lowstate_from_idl(msg: LowState_) -> np.ndarray:
    a = new_lowstate()
    a["version"], a["mode_pr"], a["mode_machine"], a["tick"] = msg.version, msg.mode_pr, msg.mode_machine, msg.tick
    imu, src = a["imu_state"], msg.imu_state
    imu["quaternion"], imu["gyroscope"], imu["accelerometer"] = src.quaternion, src.gyroscope, src.accelerometer
    imu["rpy"], imu["temperature"] = src.rpy, src.temperature
    ms = a["motor_state"]
    motors = msg.motor_state
    for k in _STATE_SCALARS:
        ms[k] = [getattr(m, k) for m in motors]
    ms["temperature"] = [m.temperature for m in motors]
    ms["sensor"] = [m.sensor for m in motors]
    ms["reserve"] = [m.reserve for m in motors]
    wr = msg.wireless_remote  # uint8 arrays come back as bytes
    a["wireless_remote"] = np.frombuffer(wr, np.uint8) if isinstance(wr, bytes | bytearray) else wr
    a["reserve"], a["crc"] = msg.reserve, msg.crc
    return a
