# A user's own ASCII map: apf setup=file setup.path=my_map.txt
# One text row per grid row, top row first: '.' free, '#' obstacle, 'S' start, 'G' goal.
name: file  # map: none of its own (the schema's []): the file setup.path is read
path: ???
