import sys

from cli.common import DeferredInterrupt

try:
    with DeferredInterrupt():  # Ctrl-C before the command line itself has loaded: held, then one line
        from cli.main import main
except KeyboardInterrupt:
    print("twin: stopped by SIGINT", file=sys.stderr)
    raise SystemExit(130) from None

raise SystemExit(main())
