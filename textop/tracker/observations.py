"""The observation table moved to the deploy layer (textop.control.observations): one builder for training and
deployment. This name stays for code and notes that import it from the tracker."""

from textop.control.observations import *  # noqa: F403
from textop.control.observations import ObsInputs, ObsTerm, layout, noise_scale, observe  # noqa: F401
