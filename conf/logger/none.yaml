# logger=none (the default): apf writes only its run directory (docs/tracking.md)
{}
