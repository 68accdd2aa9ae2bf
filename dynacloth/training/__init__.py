"""Training: the epoch/cycle loop, evaluation, checkpoints, logging and the CLI sub-commands.

Import train / evaluate from their modules (dynacloth.training.train, dynacloth.training.evaluate);
this package's __init__ stays light so that the CLI can import commands without loading torch.
"""
