"""Command-line interface: one module per subcommand, each with add_arguments(parser) and run(args);
main.COMMANDS names them (a module is imported only when its command runs)."""
