"""Human arm descriptions scaled to a subject."""
