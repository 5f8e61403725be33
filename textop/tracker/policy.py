"""The tracker's policy runner moved to the deploy layer (textop.control.tracker_policy); this name stays for
training tools, tests and notes that import it from the tracker."""

from textop.control.tracker_policy import (  # noqa: F401
    OnnxPolicy,
    ReferenceWindow,
    RobotState,
    TrackerPolicy,
    actor_observation,
    window_from_motion,
)
