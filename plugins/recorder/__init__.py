"""recorder plugin package."""
