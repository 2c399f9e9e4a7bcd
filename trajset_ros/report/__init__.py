"""The paper's tables, claims and figures from a build's artifacts."""
