"""``python -m omni_toolbox``: the same as the ``omni-toolbox`` command."""

from omni_toolbox.app.cli import main

main()
