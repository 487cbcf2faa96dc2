"""The ``backhoe`` command line: plan, simulate and draw the paper's figures."""
