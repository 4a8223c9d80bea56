from lcpersona.cli import main

main()
