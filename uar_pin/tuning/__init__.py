"""uar_pin.tuning."""
