from membrane_cli.cli import main

main()
