"""The supervised style model: cue features, the two heads, the MiniLM fine-tune, levels, the decision,
grouped cross-validation and calibration, the domain checks in embedding space, and the classifiers."""
