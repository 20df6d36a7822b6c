"""Output: rerun recordings of MuJoCo runs."""
