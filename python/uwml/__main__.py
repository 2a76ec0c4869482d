from uwml.cli import main

raise SystemExit(main())
