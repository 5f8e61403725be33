"""Evaluation: evaluator models, metrics, protocols and reports. Nothing else imports this layer."""
