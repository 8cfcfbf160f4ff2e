"""uar_pin.sim."""
