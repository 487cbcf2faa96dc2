"""Linkage and tip kinematics of the backhoe: the paper's equations (1)-(17) and the 3R tip chain."""
