"""Control laws (pure code: state in, command out) and the controller node that runs them.

Frames: the paper's reference frame S_R (ENU, Z up) and body frame S_B (FLU). Units SI.
"""
