"""The nonlinear-pad verification cases, one module per group (the page:
:mod:`railpad_sim.verification.pages.nonlinear_pads`)."""
