"""The deploy layer: controllers that run on the robot, their observation builders and contracts.

numpy + mujoco + onnxruntime only (never torch, never textop.tracker or textop.runtime): what is imported
here is what a robot computer needs. The runtime and the tracker's training tooling both import it.

- ``tracker_policy``: the tracker's ONNX runner (reference window + robot state -> joint targets).
- ``observations``: the tracker's observation table and term functions, one builder for training and deployment.
- ``hybrid`` / ``loco`` / ``envelope`` / ``gravity``: the locomotion-backed controller, its walking prior's
  contract and MLP, its measured speed envelope, the arms' gravity feed-forward.
- ``wbt``: holosoma's whole-body tracking policy's contract and runners.
- ``handover`` / ``standable``: the walker and the whole-body policy on one robot, and the standable projection of the
  reference the whole-body policy is given (mink IK: numpy + mujoco + a QP solver).
- ``sim_model``: the simulated G1 (``SimConfig``, ``build_model``) that training and the runtime's sim both run.
"""
