"""Offscreen rendering of motions (G1 on a checker floor, tracking camera) to .mp4 or .gif."""

from __future__ import annotations

import logging
import os
import time
from pathlib import Path

import numpy as np

from textop.errors import TextopError

log = logging.getLogger(__name__)

GL_HINT = (
    "MuJoCo found no OpenGL backend for offscreen rendering. Headless Linux: MUJOCO_GL=egl "
    "(needs libegl1, Mesa) or `apt-get install -y libosmesa6` and MUJOCO_GL=osmesa; "
    "with a desktop: MUJOCO_GL=glfw."
)


class RenderError(TextopError, RuntimeError):
    pass


GHOST_RGBA = [0.3, 0.7, 1.0, 0.35]  # the reference: translucent blue; the robot keeps its grey/white


def scene_spec(ghost: bool = False):
    """MjSpec of the G1 with a checker floor and lights (optionally a second, translucent ghost G1)."""
    import mujoco

    from textop.robot.g1 import g1_xml

    spec = mujoco.MjSpec.from_file(str(g1_xml()))
    spec.add_texture(
        name="grid", type=mujoco.mjtTexture.mjTEXTURE_2D, builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER,
        rgb1=[0.32, 0.36, 0.42], rgb2=[0.24, 0.27, 0.32], width=512, height=512,
    )  # fmt: skip
    spec.add_texture(
        name="sky", type=mujoco.mjtTexture.mjTEXTURE_SKYBOX, builtin=mujoco.mjtBuiltin.mjBUILTIN_GRADIENT,
        rgb1=[0.55, 0.65, 0.78], rgb2=[0.1, 0.12, 0.16], width=256, height=256,
    )  # fmt: skip
    mat = spec.add_material(name="grid", texrepeat=[1, 1], texuniform=True)
    mat.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = "grid"
    spec.worldbody.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 0.05], material="grid")
    spec.worldbody.add_light(
        pos=[0, 0, 4], dir=[0, 0, -1], type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL, castshadow=False
    )
    spec.visual.headlight.ambient = [0.4, 0.4, 0.4]
    spec.visual.global_.offwidth = 1920
    spec.visual.global_.offheight = 1080
    if ghost:
        ghost_spec = mujoco.MjSpec.from_file(str(g1_xml()))
        for geom in ghost_spec.geoms:
            geom.rgba = GHOST_RGBA
            geom.material = ""  # viewers that prefer a material's colour (mjviser) show the ghost's own
            geom.contype = geom.conaffinity = 0
        frame = spec.worldbody.add_frame()
        frame.attach_body(ghost_spec.body("pelvis"), "ghost_", "")
    return spec


class MotionRenderer:
    """Renders frames of (root_pos, root_quat, dof_pos) — and an optional ghost reference — to RGB arrays."""

    def __init__(self, width: int = 640, height: int = 480, ghost: bool = False):
        import mujoco

        self.model = scene_spec(ghost).compile()
        self.data = mujoco.MjData(self.model)
        self.ghost = ghost
        try:
            self.renderer = mujoco.Renderer(self.model, height=height, width=width)
        except Exception as e:  # no GL context: say what to install
            raise RenderError(f"{GL_HINT} ({type(e).__name__}: {e})") from None
        self.camera = mujoco.MjvCamera()
        self.camera.type = mujoco.mjtCamera.mjCAMERA_FREE
        self.camera.distance, self.camera.azimuth, self.camera.elevation = 3.2, 150.0, -12.0
        self._lookat = None

    def frame(self, qpos: np.ndarray, ghost_qpos: np.ndarray | None = None) -> np.ndarray:
        import mujoco

        n = 7 + 29
        self.data.qpos[:n] = qpos
        if self.ghost:
            self.data.qpos[n : 2 * n] = qpos if ghost_qpos is None else ghost_qpos
        mujoco.mj_kinematics(self.model, self.data)
        target = np.array([qpos[0], qpos[1], 0.8])
        # Smooth the camera so it follows the robot without shaking.
        self._lookat = target if self._lookat is None else 0.9 * self._lookat + 0.1 * target
        self.camera.lookat[:] = self._lookat
        self.renderer.update_scene(self.data, self.camera)
        return self.renderer.render().copy()

    def close(self) -> None:
        self.renderer.close()


def render_motion(motion, out, width: int = 640, height: int = 480, fps: float = 25.0, ghost=None,
                  progress: bool = True) -> Path:  # fmt: skip
    """Write ``motion`` (optionally with a ghost reference Motion of equal rate) as .mp4 or .gif."""
    import imageio.v2 as imageio
    from tqdm import tqdm

    from textop.motion.motion import atomic_write

    out = Path(out)
    suffix = out.suffix.lower()
    if suffix not in (".mp4", ".gif"):
        raise RenderError(f"output must end in .mp4 or .gif, got {out}")
    step = max(1, int(round(motion.fps / fps)))
    frames_idx = np.arange(0, motion.num_frames, step)
    out_fps = motion.fps / step
    qpos = np.concatenate([motion.root_pos, motion.root_quat, motion.dof_pos], axis=1)
    ghost_qpos = None
    if ghost is not None:
        ghost_qpos = np.concatenate([ghost.root_pos, ghost.root_quat, ghost.dof_pos], axis=1)
    renderer = MotionRenderer(width, height, ghost=ghost is not None)

    def write(tmp):
        kwargs = {"fps": out_fps, "format": "FFMPEG", "codec": "libx264", "macro_block_size": 8}
        if suffix == ".gif":
            kwargs = {"duration": 1.0 / out_fps, "format": "GIF", "loop": 0}
        with imageio.get_writer(tmp, **kwargs) as writer:
            t0 = time.perf_counter()
            for k, i in enumerate(tqdm(frames_idx, desc=f"render {out.name}", unit="frame", disable=not progress)):
                g = None if ghost_qpos is None else ghost_qpos[min(i, len(ghost_qpos) - 1)]
                writer.append_data(renderer.frame(qpos[i], g))
                if k == 4 and len(frames_idx) > 50:  # say up front what the whole video will take
                    rate = 5 / max(time.perf_counter() - t0, 1e-9)
                    n = len(frames_idx)
                    log.info("rendering %d frames at %dx%d, %.1f frames/s here: ~%.0f s; --fps, --width and "
                             "--height make it faster", n, width, height, rate, n / rate)  # fmt: skip

    try:
        return atomic_write(out, write)
    finally:
        renderer.close()


def render_sheet(motion, out, frames: int = 12, cols: int = 4, width: int = 400, height: int = 300, ghost=None,
                 captions=None) -> Path:  # fmt: skip
    """A contact sheet (PNG): ``frames`` evenly spaced frames of ``motion`` (and its ghost) tiled ``cols`` wide,
    each stamped with its time and ``captions[i]`` (one text per motion frame, e.g. the command)."""
    from PIL import Image, ImageDraw

    from textop.motion.motion import atomic_write

    out = Path(out)
    if out.suffix.lower() != ".png":
        raise RenderError(f"a contact sheet is a .png, got {out}")
    idx = np.linspace(0, motion.num_frames - 1, max(1, frames)).round().astype(int)
    qpos = np.concatenate([motion.root_pos, motion.root_quat, motion.dof_pos], axis=1)
    gq = None if ghost is None else np.concatenate([ghost.root_pos, ghost.root_quat, ghost.dof_pos], axis=1)
    renderer = MotionRenderer(width, height, ghost=ghost is not None)
    rows = (len(idx) + cols - 1) // cols
    sheet = Image.new("RGB", (cols * width, rows * height), "white")
    try:
        for k, i in enumerate(idx):
            renderer._lookat = None  # frames far apart: centre each on the robot
            im = Image.fromarray(renderer.frame(qpos[i], None if gq is None else gq[min(i, len(gq) - 1)]))
            text = f"t = {i / motion.fps:.1f} s" + (f"  {captions[i]}" if captions is not None else "")
            ImageDraw.Draw(im).text((8, 8), text, fill=(255, 255, 0))
            sheet.paste(im, ((k % cols) * width, (k // cols) * height))
    finally:
        renderer.close()
    return atomic_write(out, lambda tmp: sheet.save(tmp, format="PNG"))


def default_gl() -> None:
    """Pick EGL for headless machines unless the user chose a backend."""
    if "MUJOCO_GL" not in os.environ and not os.environ.get("DISPLAY"):
        os.environ["MUJOCO_GL"] = "egl"
