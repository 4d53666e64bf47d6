"""perception plugin package."""
