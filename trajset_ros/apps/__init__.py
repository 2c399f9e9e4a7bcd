"""Programs that combine layers: the demo pipeline, bag scenes for evaluation, the replay evaluation."""
