"""uar_pin.dynamics."""
