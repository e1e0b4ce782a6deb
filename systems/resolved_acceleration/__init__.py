"""Resolved-acceleration control through singularities (Wu & Lin): the RAC, DARAC and DRRAC kernels (kernels), the damping schedules (damping) and the controller block (blocks)."""
