"""The pure core: the typed scenario, paths, shapes, the formation, position laws and
their registry, the per-vehicle step, guidance, attitude, allocation, crash rules. No
socket, subprocess or process here (held by import-linter's contracts in pyproject.toml).

Frames: the paper's reference frame S_R (ENU, Z up) and body frame S_B (FLU). Units SI.
"""
