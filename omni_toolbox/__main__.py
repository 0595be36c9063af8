"""``python -m omni_toolbox``: the same as the ``omni-toolbox`` command."""

from omni_toolbox.cli import main

main()
