"""Paper-specific models and results: symmetric hybrid systems and an SHS walker's footprints
(Razavi et al. 2017), Gregg's reduced 3D compass (Gregg 2005)."""
