"""What a run is asked to do (``textop run`` / ``textop demo`` flags): one dataclass the session is built from."""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass
class RunOptions:
    script: str | None = None  # "stand:2, walk forward:4": commands and their durations (s)
    duration: float | None = None  # s; default: the script's length, or until stopped
    realtime: bool = True
    headless: bool = False  # no stdin prompt
    record: str | None = None  # run folder
    model: str | None = None  # generator checkpoint; default: the bundled one
    generator: str | None = None  # tcp://HOST:PORT of `textop serve generator`
    token: str | None = None
    policy: str | None = None  # tracker ONNX; default: the bundled one
    controller: str = "auto"  # auto | tracker | hybrid (textop.runtime.controller)
    loco_prior: str = "ppo"  # the hybrid's walking policy: ppo | fastsac
    # m/s cap on the reference's planar speed (textop.runtime.governor). None: the controller's own top walking
    # speed (the hybrid's prior: 0.55 m/s; the tracker: no cap); 0: no cap.
    max_speed: float | None = None
    robot: str = "sim"  # sim | g1
    physics: str = "auto"  # on | off (kinematic preview) | auto: on when a tracker policy is available
    net: str | None = None  # network interface of the G1
    web: bool = False
    host: str = "127.0.0.1"
    port: int = 8080
    api_port: int | None = None
    ui_fps: float = 20.0  # 3D view updates per second
    seed: int = 0
    cfg_scale: float | None = None
    onset_boost: float | None = None  # a new gesture's guidance, times cfg_scale (textop.generator.stream.ONSET_BOOST)
    gesture_temperature: float | None = None  # scale of a gesture's noise (textop.generator.stream.GESTURE_TEMPERATURE)
    symmetric: bool = False  # sideless texts sampled mirror-symmetrically (textop.generator.symmetry)
    # Generator inference: onnx (default; ~3x faster per primitive than torch for the bundled model) | torch.
    backend: str = "onnx"
    initial_text: str = "stand"
    # Simulation only: this many seconds after a fall (safety trip "fall"), put the robot back standing at
    # the start and command "stand". 0 keeps it damped on the floor (scripted runs count falls honestly).
    respawn_s: float = 0.0
    quick_commands: tuple[str, ...] = field(default_factory=tuple)
    # Refuse commands whose nearest training text is less similar than this (textop.text.understand).
    understand: bool = True
    understand_threshold: float | None = None  # None: the calibrated default
