from ba.cli import main

raise SystemExit(main())
