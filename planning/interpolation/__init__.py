"""Time-law building blocks: polynomials and splines in time."""
