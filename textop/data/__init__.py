"""Datasets: primitive windows for the generator, labels, corpus building, normalisation stats."""
