"""planning plugin package."""
