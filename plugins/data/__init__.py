"""STEP-CoT: the data engine that distils expert trajectories into training samples (``step-data``)."""
