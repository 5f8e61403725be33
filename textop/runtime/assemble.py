"""The parts a run is assembled from, chosen by its RunOptions: the generator (local or remote), physics or the
kinematic preview, the robot backend (simulated G1 or the real one) behind the safety layer, the script."""

from __future__ import annotations

import logging

from textop.runtime.options import RunOptions

log = logging.getLogger("textop.runtime.app")  # the messages keep the name they were always logged under


def load_generator(opts: RunOptions):
    if opts.generator:
        from textop.runtime.remote import RemoteGenerator

        return RemoteGenerator(opts.generator, token=opts.token)
    from textop.generator.model import MotionGenerator, bundled_model_path
    from textop.generator.stream import StreamingGenerator

    model = MotionGenerator.load(opts.model or bundled_model_path())
    if opts.backend == "torch":
        import torch

        # One thread: a primitive is a few small matmuls, and on a busy 2-core machine two OpenMP threads
        # thrash (measured 469 ms per primitive vs 19 ms with ONNX Runtime while a training job ran).
        torch.set_num_threads(1)
    from textop.text.base import fast_encoder

    return StreamingGenerator(model, seed=opts.seed, cfg_scale=opts.cfg_scale, backend=opts.backend,
                              symmetric=opts.symmetric, onset_boost=opts.onset_boost,
                              gesture_temperature=opts.gesture_temperature,
                              text_encoder=fast_encoder(model.config.text_encoder))  # fmt: skip


def resolve_physics(opts: RunOptions) -> bool:
    """Whether to simulate physics with a controller (True) or preview the reference kinematically."""
    from textop.runtime.controller import available_controllers

    if opts.physics not in ("auto", "on", "off"):
        raise ValueError(f"--physics must be auto, on or off, got {opts.physics!r}")
    if opts.robot == "g1" or opts.physics == "on":
        return True
    if opts.physics == "off":
        return False
    if available_controllers(opts.policy):
        return True
    log.warning("no controller is installed (no tracker policy, no locomotion prior): showing the generated motion "
                "kinematically, without physics")  # fmt: skip
    return False


def make_robot(opts: RunOptions, physics: bool = True, pose=None):
    """(safety-wrapped backend, in-process sim or None, lock-step advance or None)."""
    from textop.runtime.safety import SafetyConfig, SafetyLayer

    if not physics:
        from textop.runtime.kinematic import KinematicBackend

        kin = KinematicBackend(pose)
        return SafetyLayer(kin, SafetyConfig(ramp_s=0.0, watchdog_hz=0.0), clock=lambda: kin.time), None, kin.advance

    if opts.robot == "g1":
        if not opts.net:
            raise ValueError("--robot g1 needs --net IFACE (the network interface wired to the robot)")
        from textop.runtime.unitree import UnitreeG1Backend

        return SafetyLayer(UnitreeG1Backend(opts.net), SafetyConfig(ramp_s=3.0)), None, None
    if opts.robot != "sim":
        raise ValueError(f"--robot must be sim or g1, got {opts.robot!r}")
    from textop.control.sim_model import SimConfig, build_model
    from textop.runtime.sim import MujocoBackend, MujocoConfig

    # Physics always steps in fixed sim-time increments from the control loop (4 x 5 ms per 50 Hz tick); in
    # real-time mode the loop paces those ticks on the wall clock. A late tick on a busy machine then slows
    # the run (the page shows the real-time factor) instead of leaving the controller behind a free-running
    # simulator thread. Safety watches the simulator's own clock.
    sim = MujocoBackend(MujocoConfig(realtime=False), model=build_model(SimConfig()))
    cfg = SafetyConfig(ramp_s=0.0, watchdog_hz=0.0, state_timeout_s=0.5)
    safety = SafetyLayer(sim, cfg, clock=lambda: sim.sim_time)
    return safety, sim, sim.advance


def schedule(script: str | None):
    if not script:
        return []
    from textop.generator.schedule import parse_schedule

    return parse_schedule(script)
