"""From records to numbers (docs/model.md §7): run metrics and the statistics behind them.

    stats.py      t quantiles, block means, rank tests and correlation
    intervals.py  the one interval rule (95% t, cut at a metric's range; seeds alone below
                  three) and the one way to print an interval
    metrics.py    every run metric of a seed and its range, aggregated over seeds
"""
