"""Programs that combine layers: the demo pipeline, bag scenes, the replay evaluation."""
