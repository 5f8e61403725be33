"""The deploy layer: controllers that run on the robot, their observation builders and contracts.

numpy + mujoco + onnxruntime only (never torch, never textop.tracker or textop.runtime): what is imported
here is what a robot computer needs. The runtime and the tracker's training tooling both import it.
"""
