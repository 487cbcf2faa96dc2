"""Geometric paths: where the bucket teeth go (tip paths) and the joint paths that follow them."""
