"""uar_pin.jobs."""
