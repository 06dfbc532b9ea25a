"""The ``growshell`` command line: one module per subcommand, :func:`main.main` dispatches."""
