"""Learning: the STEP model, encoding canonical samples for it, and `step-train` (fine-tuning on STEP-CoT)."""
