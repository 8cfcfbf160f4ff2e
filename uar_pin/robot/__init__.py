"""uar_pin.robot."""
