"""The application: the command line, the pipeline from problem file to run folder, batches,
run folders, reports and plots, exit codes.

- :mod:`~seds_casadi.app.cli`: ``seds-casadi`` and its commands (:mod:`~seds_casadi.app.verify_command`,
  :mod:`~seds_casadi.app.deploy`, :mod:`~seds_casadi.app.simulate_command`);
- :mod:`~seds_casadi.app.pipeline`, :mod:`~seds_casadi.app.batch`: problem file -> run folder,
  many problem files -> a batch folder;
- :mod:`~seds_casadi.app.rundir`: output paths (checked first, staged, moved in whole);
- :mod:`~seds_casadi.app.report`, :mod:`~seds_casadi.app.plotting`,
  :mod:`~seds_casadi.app.rollout_figure`: verify.json, report.md,
  report.html and their figures;
- :mod:`~seds_casadi.app.errors`: exit codes and the machine-readable ``error`` object;
- :mod:`~seds_casadi.app.inputs`: ``--data`` and number options.

May import: :mod:`seds_casadi.core`, :mod:`seds_casadi.model`, :mod:`seds_casadi.data`,
:mod:`seds_casadi.simulate`, :mod:`seds_casadi.nlp`, :mod:`seds_casadi.verification`,
:mod:`seds_casadi.fit`, :mod:`seds_casadi.io`: the top of the house, which none imports.
"""
