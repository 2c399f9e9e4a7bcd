"""The offline builder: scenes -> clusters -> sampled sets -> metrics -> artifacts."""
