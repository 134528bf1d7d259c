site_name: frfid
site_description: Connection stiffness and damping from FRFs measured with and without the connections
docs_dir: docs
site_dir: site
strict: true
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
nav:
  - Getting started: getting-started.md
  - Documentation map: README.md
  - Using frfid:
      - Measuring: measuring.md
      - Command line: cli.md
      - Reports: reports.md
      - Checks: checks.md
      - File formats: file-formats.md
      - Bands: bands.md
      - Joints: joints.md
      - Virtual points: virtual-points.md
      - Bad input: bad-input.md
      - Python API: api.md
      - API reference: reference.md
  - How it works:
      - Method: method.md
      - Noise: noise.md
      - Validation: validation.md
      - Performance: performance.md
      - Development: development.md
      - Testing: testing.md
hooks:
  - scripts/mkdocs_hooks.py
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: numpy
            show_source: false
            members_order: source
            heading_level: 3
