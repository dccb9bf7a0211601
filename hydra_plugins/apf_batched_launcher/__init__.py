"""`hydra/launcher=batched`: train a whole apf sweep in a few vectorised batches."""
