"""backhoe-planner's pure library: machine model, linkage kinematics, time laws and planners.

Nothing here knows about HTTP. Units are SI throughout (m, rad, s, N, kg); arrays are time-major
(shape (N,) or (N, 3), the last axis ordered boom, stick, bucket).
"""
