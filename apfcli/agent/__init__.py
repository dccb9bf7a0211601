"""The agent (docs/model.md §4.2, §5, §6): what it knows, how it chooses, how it explores.

    belief.py   discovered obstacles, the P-table, Pnet, P_act and the potential action
    levels.py   the levels of autonomy and their registry (`LEVELS`, `@level`)
    shell.py    the ε-greedy shell the levels run in, and softmax sampling
    epsilon.py  the ε schedule

The agent knows its own dynamics and what it has sensed, never the map or the true field.
"""
