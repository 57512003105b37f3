"""``python -m gesturedata``: the gesturedata command."""

from gesturedata.cli import main

main()
