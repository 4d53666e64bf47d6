"""sapien_env plugin package."""
