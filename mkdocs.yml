# The documentation site: `pip install ".[docs]" && mkdocs serve` (or `mkdocs build --strict`,
# as CI runs it: a broken link, a page missing from the nav or a docstring that does not render
# fails the build).
site_name: seds_casadi
site_description: Stable Estimator of Dynamical Systems (SEDS) written as CasADi NLPs, with independent stability verification
site_url: https://seds-casadi.github.io/seds_casadi/
repo_url: https://github.com/seds-casadi/seds_casadi
repo_name: seds_casadi
copyright: Copyright &copy; 2026 seds_casadi developers, BSD-3-Clause
docs_dir: docs
strict: true
exclude_docs: |
  _ext/

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
  palette:
    - scheme: default
      toggle: {icon: material/weather-night, name: Dark mode}
    - scheme: slate
      toggle: {icon: material/weather-sunny, name: Light mode}

markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences
  - pymdownx.snippets:
      # the home page and the changelog are README.md and CHANGELOG.md themselves
      base_path: ["."]
      check_paths: true

plugins:
  - search
  - mkdocs-jupyter:
      # the notebook is stored executed (examples/tutorial.py -> examples/tutorial.ipynb); CI runs
      # it again in the slow step, so the build only renders it
      execute: false
      include: ["*.ipynb"]
      include_source: true
  - mkdocstrings:
      handlers:
        python:
          paths: ["."]
          options:
            extensions:
              - docs/_ext/sphinx_roles.py:SphinxRoles
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            show_root_full_path: false
            show_signature_annotations: true
            separate_signature: true
            members_order: source
            filters: ["!^_"]
            heading_level: 2
            merge_init_into_class: true

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn

nav:
  - Home: index.md
  - Tutorial: tutorial.ipynb
  - Guide:
      - Problem files: problem_format.md
      - Model files: model_format.md
      - Verification: verification.md
      - Deployment: deploy.md
      - Examples: examples.md
      - Robustness: robustness.md
  - Background:
      - Theory: theory.md
      - Design: design.md
      - Conventions: conventions.md
      - Benchmarks: benchmarks.md
  - API reference:
      - Overview: api/index.md
      - Estimator (SEDS): api/estimator.md
      - Model (GMM): api/model.md
      - Demonstrations and loaders: api/data.md
      - Verification: api/verification.md
      - Rollouts: api/simulate.md
      - Export: api/export.md
      - Exceptions: api/exceptions.md
      - Obstacles: api/obstacles.md
  - Changelog: changelog.md
