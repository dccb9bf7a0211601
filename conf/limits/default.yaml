# What one job may take, checked before anything runs (apfcli/run/limits.py, docs/model.md §9).
#     apf limits.memory_gb=4 ...      refuse jobs estimated to need more than 4 GiB
#     apf limits.moves=1e11 ...       allow up to 1e11 moves (episodes × max_steps × seeds)
memory_gb: null   # estimated peak memory of a job; null: half of this machine's RAM
moves: 1.0e10     # episodes × max_steps × seeds at most
map_side: 41      # the longer side of a map at most (larger maps: raise it, mind memory)
