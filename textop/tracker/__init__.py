"""Universal motion tracker (paper: "Dynamic Motion Tracking" + Appendix "Motion Tracking Policy").

- ``config``: typed configs; presets ``paper`` (the appendix tables), ``cpu`` (trains here), ``filter``.
- ``sim``: batched C-MuJoCo G1 (``mujoco.rollout`` thread pool, contact sensors, batched kinematics) on the
  deploy layer's model (textop.control.sim_model).
- ``motion_lib``: reference clips with FK/velocities precomputed; adaptive start sampling.
- ``terms``: one pure function per reward / termination row (observations: textop.control.observations).
- ``env``: ``TrackingEnv`` (rsl-rl VecEnv): resets, DR, pushes, rewards, terminations, observations.
- ``train``: PPO (rsl-rl-lib) loop with resumable checkpoints, TensorBoard, metrics.jsonl.
- ``export`` / ``hybrid_export``: single-file ONNX with metadata (the runner: textop.control.tracker_policy).
- ``evaluate`` / ``metrics`` / ``filter`` / ``curves``: paper metrics, data filtering, training curves.
"""
