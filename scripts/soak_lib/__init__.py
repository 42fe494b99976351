"""The pieces of scripts/soak (issue 16)."""
