"""Evaluations of the paper's controller beyond the model it was designed on."""
