"""The analysis layer: Poincaré fixed points and eigenvalues on either engine, the restricted map of a
hybrid zero dynamics, and verdicts on MuJoCo runs."""
