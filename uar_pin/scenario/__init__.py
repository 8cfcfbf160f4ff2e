"""uar_pin.scenario."""
