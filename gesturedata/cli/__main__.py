"""``python -m gesturedata.cli``: the gesturedata command."""

from gesturedata.cli import main

main()
