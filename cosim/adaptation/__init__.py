"""Adaptations: sources of the controllers' modulation inputs (chi_mod, omega_mod) or of the
force they read, outside the seed's controller: the load- and weight-following unloading
thresholds and the timed baseline (an ablation)."""
