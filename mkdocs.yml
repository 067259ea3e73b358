# The documentation site: mkdocs build --strict (CI), mkdocs serve (locally, http://127.0.0.1:8000/).
# The pages are docs/*.md, read on the repository too; the API page is rendered from the docstrings.
site_name: lavqa_sumo
site_description: Decision latency and the safety of remotely assisted automated vehicles, on Eclipse SUMO
docs_dir: docs
site_dir: site
exclude_docs: |
  console_screenshot.py
  hooks/
hooks:
  - docs/hooks/pages.py

theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy

nav:
  - Home: index.md
  - The study:
      - The study and its verdict: study.md
      - Sensitivity: sensitivity.md
      - Latency as a distribution: latency.md
      - "Surrogate safety: SSM, TTC, ROC": ssm.md
      - "Traffic engineers' networks": networks.md
      - "A whole network: the scan": scan.md
      - Calibration: calibration.md
  - Using it:
      - Scenarios: scenarios.md
      - Sweeps: sweeps.md
      - The operator console: console.md
      - Python API: api.md
  - Inside:
      - The risk layer: risk.md
      - Performance: performance.md

# broken links, missing anchors and pages left out of the nav are warnings, so --strict fails on them
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

markdown_extensions:
  - toc:
      permalink: true
  - tables
  - admonition
  - pymdownx.superfences

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            # the docstrings are plain text with reST roles, no sections to parse
            docstring_style: null
            show_source: false
            show_if_no_docstring: true
            show_root_heading: true
            show_root_full_path: true
            show_signature_annotations: true
            separate_signature: true
            members_order: source
            heading_level: 2
