"""The xytable project command (``./xytable``): dispatches subcommands."""
import sys


def main(argv=None):
    print('placeholder', argv)


if __name__ == '__main__':
    sys.exit(main())
