"""High-fidelity study: adjusted controllers (Sec. VI-C, App. D) and the coupled fluid-MBS run."""
