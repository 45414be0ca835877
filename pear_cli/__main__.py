from pear_cli.app import main

main()
