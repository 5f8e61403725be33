"""The simulated G1 as training and the runtime's MuJoCo backend both run it: ``build_model(SimConfig())``.

One model builder below both, so a policy is trained and then run in simulation on the same contact setup,
solver settings and actuators (the runtime's sim backend and the tracker's batched env read it).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco

from textop.robot import BODY_NAMES, END_EFFECTORS, FEET_BODIES, g1_spec


@dataclass
class SimConfig:
    sim_dt: float = 0.005  # 200 Hz physics
    decimation: int = 4  # 50 Hz policy
    nthread: int = 2  # mujoco.rollout thread pool
    iterations: int = 10  # Newton solver iterations (mjlab's tracking setting)
    ls_iterations: int = 20
    self_collisions: bool = True
    foot_friction: float = 0.6  # nominal foot friction (mjlab); DR overrides it per env

    @property
    def policy_dt(self) -> float:
        return self.sim_dt * self.decimation


# Bodies whose contacts count as "undesired": every collision body except the end-effectors.
UNDESIRED_BODIES: tuple[str, ...] = tuple(b for b in BODY_NAMES if b not in END_EFFECTORS)


def build_model(cfg: SimConfig) -> mujoco.MjModel:
    """G1 + floor + 29 PD position actuators (armature gains, effort limits) + contact sensors.

    ``textop.robot.g1_spec(floor=True, actuators=True)`` plus what training needs:
    mjlab's contact setup (feet condim 3 with priority, other geoms frictionless condim 1), the
    solver settings of mjlab's tracking task, and per-body contact sensors.
    """
    spec = g1_spec(floor=True, actuators=True, timestep=cfg.sim_dt)
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.cone = mujoco.mjtCone.mjCONE_PYRAMIDAL
    spec.option.solver = mujoco.mjtSolver.mjSOL_NEWTON
    spec.option.iterations = cfg.iterations
    spec.option.ls_iterations = cfg.ls_iterations
    # Visual meshes are dead weight for training (tens of MB per model copy, and one copy per env):
    # drop them; every body has an explicit <inertial>, so masses do not change.
    for g in list(spec.geoms):
        if g.contype == 0 and g.conaffinity == 0 and g.type == mujoco.mjtGeom.mjGEOM_MESH:
            spec.delete(g)
    for mesh in list(spec.meshes):
        spec.delete(mesh)
    for g in spec.geoms:
        if g.name == "floor":
            continue
        if "foot" in g.name:
            g.condim, g.priority = 3, 1
            g.friction = [cfg.foot_friction, g.friction[1], g.friction[2]]
        else:
            g.condim = 1
        if not cfg.self_collisions:
            g.contype, g.conaffinity = 2, 1  # robot geoms collide with the floor (1/1) only
    # Contact sensors: net force on each foot, "found" on every other body.
    for b in FEET_BODIES:
        spec.add_sensor(
            name=f"contact_{b}", type=mujoco.mjtSensor.mjSENS_CONTACT, objtype=mujoco.mjtObj.mjOBJ_BODY,
            objname=b, intprm=[1 | 2, 3, 1],  # data: found|force; reduce: netforce; num 1
        )  # fmt: skip
    for b in UNDESIRED_BODIES:
        spec.add_sensor(
            name=f"contact_{b}", type=mujoco.mjtSensor.mjSENS_CONTACT, objtype=mujoco.mjtObj.mjOBJ_BODY,
            objname=b, intprm=[1 | 2, 3, 1],
        )  # fmt: skip
    model = spec.compile()
    return model  # joint order: checked once for the asset by textop.robot.load_model


