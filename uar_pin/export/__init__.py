"""uar_pin.export."""
