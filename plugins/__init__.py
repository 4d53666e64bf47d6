"""Default plugins of the STEP framework, registered through the ``step_framework`` entry points."""
