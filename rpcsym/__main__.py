from rpcsym.cli.main import main

raise SystemExit(main())
