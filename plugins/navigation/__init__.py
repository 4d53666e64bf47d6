"""navigation plugin package."""
