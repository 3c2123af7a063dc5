# The documentation site: pip install -e '.[docs]' && AEPILCO_NOTEBOOK_QUICK=1 mkdocs build --strict
# (README, "Documentation"). tests/test_docs.py builds it so in the test suite.
site_name: aepilco-sym
site_description: PILCO and AEPILCO with symbolic (CasADi) Gaussian-process moment matching
docs_dir: docs
theme:
  name: material
  features: [navigation.sections, navigation.top, content.code.copy]

# docs/hooks.py adds the pages that live elsewhere in the repository (the notebooks,
# REPRODUCTION.md, NOTATION.md and the reproduction's figures), so nothing is copied by hand.
hooks: [docs/hooks.py]
exclude_docs: |
  /hooks.py
  /griffe_layout.py
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - The derivation:
      - notebooks.md
      - 1. The entropy objective: notebooks/01_entropy_objective.py
      - 2. Moment matching vs Monte Carlo: notebooks/02_moment_matching.py
      - 3. The exploration derivative: notebooks/03_exploration_derivative.py
      - 4. Code generation: notebooks/04_code_generation.py
      - 5. Learning the swing-up: notebooks/05_cartpole_learning.py
      - 6. The information gain: notebooks/06_information_gain.py
  - User guide:
      - Your own system: guide/own-system.md
      - The learner's settings: guide/settings.md
      - Exploration modes: guide/exploration.md
      - Constraints: guide/constraints.md
      - Gymnasium: guide/gymnasium.md
      - Exporting a policy: guide/export.md
      - Logged transitions: guide/offline.md
  - Reproduction: REPRODUCTION.md
  - Reference:
      - Notation: NOTATION.md
      - aepilco_sym: api/index.md
      - problems: api/problems.md
      - gp: api/gp.md
      - policy: api/policy.md
      - plant: api/plant.md
      - objective: api/objective.md
      - codegen: api/codegen.md
      - learning: api/learning.md
      - envs: api/envs.md
      - runs: api/runs.md

markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences
  - pymdownx.snippets:
      # README sections are included, not copied: --8<-- "README.md:NAME" reads the lines
      # between <!-- --8<-- [start:NAME] --> and <!-- --8<-- [end:NAME] --> in README.md
      base_path: [!relative $config_dir]
      check_paths: true

plugins:
  - search
  - mkdocs-jupyter:
      include: ["notebooks/[0-9][0-9]_*.py"]
      # AEPILCO_DOCS_EXECUTE=false renders the notebooks without running them (a fast preview)
      execute: !ENV [AEPILCO_DOCS_EXECUTE, true]
      allow_errors: false  # a notebook that raises (a failing live check) fails the build
      cache: false         # its cache ignores AEPILCO_NOTEBOOK_QUICK and _common.py
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            extensions: [docs/griffe_layout.py]
            docstring_style: google
            filters: ["!^_", "^__call__$", "^__version__$"]  # underscore names hidden, but these
            merge_init_into_class: true
            members_order: source
            show_source: false
            show_if_no_docstring: true
            show_root_heading: true
            show_root_full_path: true
            show_signature_annotations: true
            separate_signature: true
            heading_level: 1
