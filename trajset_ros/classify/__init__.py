"""Scene classification (Algorithm 1): lane graph, settings, ground truth, evaluation."""
