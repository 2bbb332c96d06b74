"""The command-line programs: ``qbotd`` and its subcommands, and ``qbotctl``."""
