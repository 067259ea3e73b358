"""The ego's own motion: its plan, the longitudinal controller, and the reference trajectory it follows."""
