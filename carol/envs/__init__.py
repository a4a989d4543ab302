"""Small contextual Gymnasium environments for testing CARoL (optional extras: see each module)."""
