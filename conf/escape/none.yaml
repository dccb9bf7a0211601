# No escape: the agent has no remedy for local minima of its potential (what the thesis ran).
name: none
