## rosdoc2 configuration (referenced from package.xml's <export>): build doc/ as it is.
type: 'rosdoc2 config'
version: 1

---

settings: {
    ## The Python packages are pjm_control and pjm_sim, not one named pjm_youbot: point rosdoc2 at
    ## one of them so that their parent (the package root) goes on sys.path for autodoc.
    python_source: 'pjm_control',
    ## doc/api.md documents both packages with autosummary; no sphinx-apidoc pages on top.
    never_run_sphinx_apidoc: true,
}
builders:
    - sphinx: {
        name: 'pjm_youbot',
        output_dir: '',
        ## doc/ (its conf.py, index.md and pages) replaces rosdoc2's default landing page.
        sphinx_sourcedir: 'doc',
      }
