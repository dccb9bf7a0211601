"""apf: safe reinforcement learning with artificial potential fields (Bhowal 2017).

    from apfcli import train
    run = train(level="1", kappa=15, setup="1", seeds=2)
"""
from .config import ConfigError, from_dict
from .run import Run, train

__version__ = "0.1.0"
__all__ = ["train", "Run", "from_dict", "ConfigError", "__version__"]
