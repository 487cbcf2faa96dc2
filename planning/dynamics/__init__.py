"""Dynamics along a plan: the rigid-body inverse dynamics of the simulator's Pinocchio chain, the
planned load (payload, soil) and the rod forces a motion needs (``rod_forces``)."""
