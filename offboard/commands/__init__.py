"""The commands: one thin module each (add_arguments(parser), run(args) -> exit status), listed
in offboard.cli.COMMANDS. A command imports the library and the app, never another command."""
