"""Robot descriptions shipped with manipulator-diagrams (installed as ``diagrams.urdf``)."""
