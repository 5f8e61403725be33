"""`textop demo`, `textop run`, `textop serve generator`, `textop replay`."""

from __future__ import annotations

import logging
import webbrowser

from textop.cli.gen import sampling_args, sampling_options

log = logging.getLogger("textop.run")


def _common(p) -> None:
    p.add_argument("--model", default=None, help="generator checkpoint (default: the bundled model)")
    p.add_argument("--policy", default=None, help="tracker ONNX (default: the bundled policy)")
    p.add_argument("--loco-prior", default="ppo", choices=["ppo", "fastsac"], help="the hybrid's walking policy")
    p.add_argument("--controller", default="auto", choices=["auto", "tracker", "hybrid", "wbt", "handover"],
                   help="who turns the reference into joint targets: the tracker, the loco-prior hybrid, the "
                        "pretrained whole-body tracking policy (wbt), handover (the hybrid, and wbt or a --policy "
                        "fine-tuned from it for squats, bows, kicks and jumps), or auto (the best-ranked installed "
                        "one; default)")  # fmt: skip
    p.add_argument("--max-speed", type=float, default=None,
                   help="m/s cap on the reference's walking speed in every direction (default: the controller's "
                        "measured envelope, the hybrid's 0.55 forward, 0.30 backward, 0.20 sideways; "
                        "0: none)")  # fmt: skip
    p.add_argument("--generator", default=None, help="tcp://HOST:PORT of a `textop serve generator`")
    p.add_argument("--token", default=None, help="token for the remote generator / API beyond loopback")
    p.add_argument("--seed", type=int, default=0)
    sampling_args(p)
    p.add_argument("--gen-backend", default="onnx", choices=["torch", "onnx"], help="generator inference")
    p.add_argument("--robot", default="sim", choices=["sim", "g1"], help="simulated G1 or the real one (DDS)")
    physics_help = "on: physics + tracker; off: kinematic preview of the reference; auto: on if a policy exists"
    p.add_argument("--physics", default="auto", choices=["auto", "on", "off"], help=physics_help)
    p.add_argument("--net", default=None, help="network interface wired to the G1 (with --robot g1)")
    p.add_argument("--record", default=None, help="run folder for the recording")
    p.add_argument("--api-port", type=int, default=None, help="serve the HTTP command API on this port (0: any free)")
    p.add_argument("--host", default="127.0.0.1", help="address for the web page and API (default loopback)")
    p.add_argument(
        "--respawn-after",
        dest="respawn_s",
        type=float,
        default=None,
        help="sim: stand the robot up again this many s after a fall (demo default 2, run default off)",
    )


def register(sub) -> None:
    demo = sub.add_parser("demo", help="the simulated G1 with the bundled models and a web page to type commands")
    demo.add_argument("--port", type=int, default=8080, help="web page port (default 8080; 0: any free port)")
    demo.add_argument("--no-browser", action="store_true", help="don't open a browser")
    demo.add_argument("--duration", type=float, default=None, help="stop after this many seconds")
    _common(demo)
    demo.set_defaults(func=cmd_demo)

    run = sub.add_parser("run", help="run a text script or an interactive prompt through generator + tracker")
    run.add_argument("--script", default=None, help="'stand:2, walk forward:4, wave left hand:3' (seconds)")
    run.add_argument("--duration", type=float, default=None, help="seconds (default: the script's length)")
    run.add_argument("--headless", action="store_true", help="no stdin prompt")
    run.add_argument("--realtime", dest="realtime", action="store_true", default=True, help="wall clock (default)")
    run.add_argument("--no-realtime", dest="realtime", action="store_false", help="lock-step, as fast as possible")
    run.add_argument("--web", action="store_true", help="also serve the web page")
    run.add_argument("--port", type=int, default=8080, help="web page port with --web (default 8080; 0: any free)")
    _common(run)
    run.set_defaults(func=cmd_run)

    serve = sub.add_parser("serve", help="serve a component over the network")
    ssub = serve.add_subparsers(dest="serve_what", metavar="WHAT", required=True)
    gen = ssub.add_parser("generator", help="serve the motion generator for `textop run --generator`")
    gen.add_argument("--bind", default="127.0.0.1:5555", help="HOST:PORT to listen on")
    gen.add_argument("--token", default=None, help="required when binding beyond loopback")
    gen.add_argument("--model", default=None)
    gen.add_argument("--seed", type=int, default=0)
    sampling_args(gen)
    gen.add_argument("--gen-backend", default="onnx", choices=["torch", "onnx"])
    gen.set_defaults(func=cmd_serve_generator)

    rep = sub.add_parser("replay", help="replay a recorded run: summary, video with the reference as a ghost")
    rep.add_argument("run_dir")
    rep.add_argument("--video", default=None, help="write out.mp4 / out.gif")
    rep.add_argument("--fps", type=float, default=25.0, help="video frame rate (default 25)")
    rep.add_argument("--width", type=int, default=640)
    rep.add_argument("--height", type=int, default=480)
    rep.add_argument("--sheet", default=None, help="write a contact sheet (PNG): frames with the ghost, time, command")
    rep.add_argument("--frames", type=int, default=12, help="frames on the contact sheet")
    rep.set_defaults(func=cmd_replay)


def _options(args, **extra):
    from textop.runtime.app import RunOptions

    return RunOptions(
        model=args.model, policy=args.policy, controller=args.controller, loco_prior=args.loco_prior,
        max_speed=args.max_speed,
        generator=args.generator, token=args.token, seed=args.seed,
        backend=args.gen_backend, **sampling_options(args),
        robot=args.robot,
        physics=args.physics, net=args.net,
        record=args.record,
        api_port=args.api_port, host=args.host, respawn_s=args.respawn_s or 0.0, **extra,
    )  # fmt: skip


def _run(opts) -> int:
    from textop.runtime.app import Session

    session = Session(opts)
    summary = session.run()
    from textop.runtime.app import summary_text

    print(summary_text(summary), flush=True)
    if opts.record:
        log.info("full summary: %s/summary.json", opts.record)
    return 0 if not summary["safety_trips"] else 1  # a fall or trip is a failure (2 is for usage errors)


def cmd_demo(args) -> int:
    from textop.runtime.app import Session

    if args.respawn_s is None:
        args.respawn_s = 2.0  # a demo carries on after a fall
    opts = _options(args, web=True, port=args.port, duration=args.duration, realtime=True)
    session = Session(opts)
    session.start_interfaces()
    session.start_interfaces = lambda: None  # already up
    if not args.no_browser:
        webbrowser.open(session.ui.url)
    log.info("demo running: open %s and type a command (Ctrl-C to stop)", session.ui.url)
    try:
        session.run()
    except KeyboardInterrupt:
        session.loop.stop()
    return 0


def cmd_run(args) -> int:
    opts = _options(args, script=args.script, duration=args.duration, realtime=args.realtime,
                    headless=args.headless, web=args.web, port=args.port)  # fmt: skip
    return _run(opts)


def cmd_serve_generator(args) -> int:
    from textop.runtime.app import RunOptions, load_generator
    from textop.runtime.remote import GeneratorServer

    gen = load_generator(
        RunOptions(model=args.model, seed=args.seed, backend=args.gen_backend, **sampling_options(args))
    )
    server = GeneratorServer(gen, args.bind, token=args.token)
    try:
        server.serve_forever()
    except KeyboardInterrupt:
        pass
    finally:
        server.close()
    return 0


def cmd_replay(args) -> int:
    import numpy as np

    from textop.runtime.recorder import load_recording
    from textop.runtime.replay import replay_video

    data, events, _ = load_recording(args.run_dir)
    n = len(data["t"])
    cmds = [e["text"] for e in events if e["kind"] == "command"]
    log.info("%s: %d ticks (%.1f s), commands: %s", args.run_dir, n, n / 50.0, ", ".join(cmds))
    if not np.isnan(data["robot_root_pos"]).any():
        from textop.runtime.replay import command_table

        log.info("per command (start in robot time, s; wrist z above the pelvis L/R, m; reference -> robot):")
        for r in command_table(args.run_dir):
            log.info("  %5.1f s %-24s wrists %s -> %s  travel %.2f -> %.2f m  arm error %.3f rad  arm motion %.0f %%",
                     r["start_s"], r["text"][:24], r["ref_wrist_z"], r["robot_wrist_z"], r["ref_travel_m"],
                     r["robot_travel_m"], r["arm_error_rad"], 100 * r["arm_motion_kept"])  # fmt: skip
    if args.video:
        out = replay_video(args.run_dir, args.video, width=args.width, height=args.height, fps=args.fps)
        log.info("wrote %s", out)
    if args.sheet:
        from textop.runtime.replay import replay_sheet

        log.info("wrote %s", replay_sheet(args.run_dir, args.sheet, frames=args.frames))
    return 0
