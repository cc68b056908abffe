"""Pictures of the motion: the Meshcat viewer (live and as pages), headless-Chromium
screenshots, matplotlib plots. Needs the ``viz`` extra (``pip install robodyn[viz]``)."""
