"""From config to simulation: the typed run config and the track sets a run trains on."""
