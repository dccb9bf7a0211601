"""From records to numbers (docs/model.md §7): run metrics and the statistics behind them.

    stats.py    means with 95% intervals over seeds, block means, rank correlation
    metrics.py  every run metric of a seed, aggregated over seeds
"""
