"""The paper's DART+Retarget baseline, kept apart from the product: a generator trained on human (Bandai BVH)
features (``human_features``, ``human_data``), whose output is retargeted to the G1 (``dart_retarget``)."""
