"""vlm plugin package."""
