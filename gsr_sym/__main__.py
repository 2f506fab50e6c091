from gsr_sym.cli import entry

entry()
