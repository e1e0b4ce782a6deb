"""The foundation's reference loop: joint-space PD control with gravity compensation (blocks)."""
