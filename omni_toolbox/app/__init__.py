"""The application layer: the ``omni-toolbox`` command line and the ``design`` pipeline.

It sits on top of everything else and may import any part of the toolbox; no
other module imports it (``tests/test_layers.py`` enforces the layers):

* :mod:`omni_toolbox.app.cli`: the console script, one module per subcommand;
* :mod:`omni_toolbox.app.pipeline`: derive, tune, simulate, export and report
  in one call (``omni-toolbox design``);
* :mod:`omni_toolbox.app.results`: the records the pipeline returns;
* :mod:`omni_toolbox.app.report`: ``report.md`` written from those records;
* :mod:`omni_toolbox.app.outputs` and :mod:`omni_toolbox.app.manifest`: where
  the commands may write (no input overwritten, a manifest per output folder).
"""
