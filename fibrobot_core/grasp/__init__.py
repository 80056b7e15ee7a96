"""Grasp-point decisions: which objects can be grasped, and where (SPEC 4, 6.3-6.4)."""
