"""Motions: the format, validation, importers/exporters, resampling, contacts, mirroring, features."""

from textop.motion.features import FEATURE_DIM, FeatureStats, InitPose, features_to_motion, motion_to_features  # noqa: F401
from textop.motion.mirror import mirror_motion, mirror_text  # noqa: F401
from textop.motion.motion import Motion, MotionError, load_motion, save_motion  # noqa: F401
