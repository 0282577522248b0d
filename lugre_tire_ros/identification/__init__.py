"""Tire parameters and the road's friction level from measurements (no rclpy here).

fit: least squares of parameters against measured forces; level: the online friction-level
filter; tir and magic_formula: Magic Formula .tir files, which fit_tir fits the model to.
Guides: doc/friction.md, doc/vehicle-fit.md, doc/tir.md.
"""
