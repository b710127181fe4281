"""The closed-loop engine: sampling, integration, events, results."""
