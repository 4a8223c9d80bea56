"""Test-wide settings."""

from __future__ import annotations

import os

from lcpersona.interpret.cache import default_cache_dir

# Derived model files (the fine-tuned MiniLM, optimised ONNX graphs) depend only on the data and the
# code: every test, and every process a test starts, shares the user's copy even where a test gives
# itself an empty LCPERSONA_CACHE, so the one-time fine-tuning runs once, not once per test folder.
os.environ.setdefault("LCPERSONA_MODELS", str(default_cache_dir()))
