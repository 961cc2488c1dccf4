"""sumo-rail."""
