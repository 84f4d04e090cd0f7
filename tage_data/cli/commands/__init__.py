"""One module per command (or command group). Keep heavy imports inside the command functions."""
