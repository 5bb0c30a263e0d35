site_name: cpgwalk
site_description: Evolve Matsuoka CPG controllers for a five-link planar biped
repo_name: cpgwalk
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [src]
          options:
            show_source: false
            docstring_style: google
            show_root_heading: true
            members_order: source
hooks:
  - docs/hooks.py
exclude_docs: |
  hooks.py
validation:
  anchors: warn
markdown_extensions:
  - tables
  - admonition
  - toc:
      permalink: true
  - pymdownx.superfences
nav:
  - Home: index.md
  - Tutorial — reproduce the paper: tutorial.md
  - The paper, reproduced: reproduce/report.md
  - The model: model.md
  - Gait analysis: analysis.md
  - How-to:
      - Your own terrain: howto/terrain.md
      - Your own body: howto/body.md
      - Co-evolve the body: howto/morphology.md
      - Your own network template: howto/network.md
      - Your own optimizer: howto/optimizer.md
      - Quality diversity (MAP-Elites, CMA-ME): howto/qd.md
      - Your own objective: howto/objective.md
      - Robust walking (vary, balance, incremental): howto/robust.md
      - A cluster (Ray) and sweeps: howto/cluster.md
      - A GPU: howto/gpu.md
      - A real walker: howto/hardware.md
      - MuJoCo: howto/mujoco.md
      - Gymnasium and RL: howto/gym.md
  - Reference:
      - Command line: cli.md
      - Configuration: configuration.md
      - Run directory: rundir.md
      - Python API: api.md
  - Results: results.md
  - The robust-walking study:
      - Round one — the objective: study/round-1.md
      - Round two — varied conditions, quality diversity: study/round-2.md
      - Round three — budget, selection, the sensed slope, repertoires: study/round-3.md
      - Round four — the crossing, servo reflexes, courses: study/round-4.md
  - Performance: performance.md
  - Architecture: architecture.md
