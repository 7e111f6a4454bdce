import sys

try:
    from cli.main import main
except KeyboardInterrupt:  # Ctrl-C before the command line itself has loaded
    print("twin: stopped by SIGINT", file=sys.stderr)
    raise SystemExit(130) from None

raise SystemExit(main())
