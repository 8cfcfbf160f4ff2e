"""uar_pin.core."""
