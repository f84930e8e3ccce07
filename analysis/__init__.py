"""Reference model, metrics, identification and studies."""
