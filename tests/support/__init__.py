"""Test fixtures and helpers (not tests): imported as `support.<module>`."""
