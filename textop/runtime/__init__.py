"""Runtime: text stream -> generator -> motion buffer -> tracker -> robot backend (sim or real G1)."""
