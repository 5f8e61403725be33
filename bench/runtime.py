"""Runtime figures: text-encode, generator-step and controller-step latency (mean / p99), and the
command -> motion onset of every command with buffer underruns and safety trips over a real-time headless run
(``--seconds 600``: the 10-minute demo, the page's loop without the page).

Run: .venv/bin/python bench/runtime.py [--seconds 60] [--controller auto|hybrid|tracker|wbt] [--policy P.onnx|none]
         [--gen-backend onnx|torch]
Controller step latency is printed for every installed controller on the same machine first. The real-time run
drives the runtime's default controller (``auto``) unless --controller / --policy say otherwise (--policy none: the
kinematic preview), and types SCRIPT's commands evenly over --seconds.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

# Ten commands of every kind (walks, stands, gestures, a turn, a bow, a run), typed evenly over the run.
SCRIPT = ["walk forward", "stand", "wave left hand", "turn left", "raise both hands", "walk backwards", "stand still",
          "bow", "run", "stand"]  # fmt: skip


def stats(ms) -> str:
    ms = np.asarray(ms)
    return f"mean {ms.mean():7.2f} ms   p99 {np.percentile(ms, 99):7.2f} ms   (n={len(ms)})"


def controller_latency(ticks: int = 500) -> dict[str, np.ndarray]:
    """ms per ``act`` of every installed controller, each driving the simulated G1 for ``ticks`` lock-step ticks
    of a walking reference (one thread, same machine, same run)."""
    from textop.control.sim_model import SimConfig, build_model
    from textop.robot import DEFAULT_DOF_POS
    from textop.robot.state import ReferenceWindow
    from textop.runtime.controller import available_controllers, make_controller
    from textop.runtime.sim import MujocoBackend, MujocoConfig

    out = {}
    for name in available_controllers():
        ctrl = make_controller(name)
        sim = MujocoBackend(MujocoConfig(realtime=False), model=build_model(SimConfig()))
        sim.start()

        def window(i, k=ctrl.window):
            t = (i + np.arange(k)) * 0.02
            pos = np.stack([0.4 * t, 0 * t, np.full(k, 0.76)], -1)
            return ReferenceWindow(pos, np.tile([1.0, 0, 0, 0], (k, 1)), np.tile(DEFAULT_DOF_POS, (k, 1)),
                                   np.zeros((k, 29)))  # fmt: skip

        ctrl.reset(sim.read_state(), window(0))
        ms = []
        for i in range(ticks):
            state = sim.read_state()
            t0 = time.perf_counter()
            cmd = ctrl.act(state, window(i))
            ms.append((time.perf_counter() - t0) * 1e3)
            sim.send(cmd)
            sim.advance(0.02)
        out[name] = np.array(ms[20:])
    return out


def main() -> None:
    import torch

    from textop.generator.model import MotionGenerator, bundled_model_path
    from textop.generator.stream import StreamingGenerator
    from textop.runtime.app import RunOptions, Session
    from textop.text import get_encoder

    ap = argparse.ArgumentParser()
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--controller", default="auto", help="the real-time run's controller (default: the runtime's)")
    ap.add_argument("--policy", default=None, help="a controller file for the run ('none': the kinematic preview)")
    ap.add_argument("--gen-backend", default="onnx", choices=["torch", "onnx"])
    args = ap.parse_args()
    torch.set_num_threads(1)

    from textop.generator.stream import model_vocabulary
    from textop.text.minilm import MiniLMEncoder

    enc = get_encoder("minilm-onnx")  # what the runtime embeds commands with (textop.text.base.fast_encoder)
    model = MotionGenerator.load(bundled_model_path())
    vocab = model_vocabulary(model, enc)
    slow = MiniLMEncoder(backend="torch")
    from pathlib import Path

    from textop.eval.behaviour import read_vocabulary

    # What people type, each text new to the encoder's cache when it is understood (as a command the stream has
    # not seen): the phrasings of both robot-benchmark files.
    bench = Path(__file__).resolve().parent
    typed = list(dict.fromkeys(p for f in ("vocabulary.tsv", "vocabulary_heldout.tsv")
                               for _, p in read_vocabulary(bench / f)))  # fmt: skip
    for e in (enc, slow):
        e.encode(["warm up"])

    def understand_new(text):
        enc._cache.pop(" ".join(text.split()), None)
        vocab.understand(text)

    parts = {
        "text tokenizer": lambda t: enc.tokenize([t]),
        f"text model ({enc.backend}, 1 thr)": lambda t: enc._embed([t]),
        "text model (torch, 1 thr)": lambda t: slow._embed([t]),
        "new text understood": understand_new,  # encode + nearest phrasing + spelling fix (+ its encode)
        "  of which not known": understand_new,  # the same, on the texts that are not a known phrasing verbatim
        "text encode (cached)": lambda t: enc.encode([typed[0]]),
    }
    unknown = [t for t in typed if t not in vocab.target]
    for name, fn in parts.items():
        ms = []
        for text in unknown if name.endswith("not known") else typed:
            t0 = time.perf_counter()
            fn(text)
            ms.append((time.perf_counter() - t0) * 1e3)
        print(f"{name:<27}{stats(ms)}")

    gen = StreamingGenerator(model, backend=args.gen_backend)
    gen.reset()
    steps = []
    for i in range(60):
        t0 = time.perf_counter()
        gen.step("walk" if i % 20 < 10 else "stand")
        steps.append((time.perf_counter() - t0) * 1e3)
    print(f"generator step ({args.gen_backend:5s})     {stats(steps[5:])}")

    for name, ms in controller_latency().items():
        print(f"{name + ' step':<27}{stats(ms)}   (lock-step, walking reference)")

    kinematic = args.policy == "none"
    opts = RunOptions(duration=args.seconds, headless=True, policy=None if kinematic else args.policy,
                      controller=args.controller, physics="off" if kinematic else "auto",
                      backend=args.gen_backend)  # fmt: skip
    session = Session(opts)
    texts = SCRIPT
    period = args.seconds / (len(texts) + 1)

    sent = set()

    def until(t: float) -> bool:
        k = int(t / period)
        if 1 <= k <= len(texts) and k not in sent:
            sent.add(k)
            session.submit(texts[k - 1], "bench")
        return False

    session.start_interfaces()
    stats_ = session.loop.run(duration_s=args.seconds, until=until)
    session.close()
    print(f"controller: {session.controller_name} (--controller {args.controller})")
    print(f"{session.controller_name + ' step in the loop':<27}{stats(stats_.tracker_ms)}")
    on = np.array(stats_.onsets_s)
    for text, s in zip(stats_.onset_texts, on, strict=True):
        print(f"  onset {s * 1e3:6.1f} ms  {text!r}")
    missing = len(texts) - len(on)
    print(f"command -> motion onset    mean {on.mean() * 1e3:7.1f} ms   max {on.max() * 1e3:7.1f} ms   (n={len(on)} of "
          f"{len(texts)} commands{f'; {missing} without an onset' if missing else ''})")  # fmt: skip
    b = session.buffer.stats()
    tick_p99 = np.percentile(stats_.tick_ms, 99)
    under = f"{b['underruns']} buffer underruns ({b['synthetic_frames']} frames)"
    head = f"{args.seconds:.0f}-s real-time run: {stats_.ticks} ticks, {stats_.overruns} late"
    print(f"{head}, {under}, tick p99 {tick_p99:.2f} ms")
    print(f"generator step in the loop {stats(session.worker.step_ms)}")
    trips = session.robot.stats.trips
    falls = ", ".join(f"{t.reason} at {t.time:.1f} s" for t in trips) or "none"
    print(f"safety trips (falls included): {len(trips)} ({falls}); lowest pelvis {session.min_pelvis:.2f} m")


if __name__ == "__main__":
    main()
