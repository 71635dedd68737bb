"""The `lowpoly` command line: a thin layer that parses flags and calls the public Python functions.

Bad input of any kind prints one line on stderr and exits with status 2; no partial output file is left.
"""

from __future__ import annotations

import argparse
import os
import sys
import textwrap

from ._flags import to_flags
from .errors import InputError
from .options import DEFAULT_FACES, DEFAULT_SIZE, STYLIZE_PARAMETERS

EPILOG_STYLIZE = """\
examples:
  lowpoly stylize example:astronaut -o astronaut.svg
  lowpoly stylize photo.jpg -o art.svg --method alps --faces 512 --palette borkfest
  lowpoly stylize photo.jpg -o art.svg --method alps --symmetry --palette slowly
  lowpoly stylize photo.jpg -o fox.svg --method alps --guidance sds --prompt "a red fox" --model models/sd15 --depth-model models/dpt
  lowpoly stylize photo.jpg -o art.svg --method thinning --points 800 --contrast 8 --weights mask.png
  lowpoly stylize photo.jpg -o art.svg --method artistic --faces 1000 --lambda 0.7
  lowpoly stylize photo.jpg -o art.svg -o art.png --faces 512 --palette borkfest
  lowpoly stylize photo.jpg -o art.svg --palette '#202215,#ca5a2e,#dfd785' --colors softmax
  lowpoly stylize photo.jpg -o art.json --palette auto:16 --seed 3 --size 1024
  cat photo.jpg | lowpoly stylize - -o - --format svg > art.svg
"""

EPILOG_INFO = """\
examples:
  lowpoly info art.svg
  lowpoly info art.json
  lowpoly info art.svg --json
"""

EPILOG_FABRICATE = """\
examples:
  lowpoly fabricate art.json --as mosaic --width-mm 300 -o panda-mosaic
  lowpoly fabricate art.svg --as stencil --width-mm 250 --bridge-mm 2
  lowpoly fabricate art.json --as patchwork --width-mm 900 --seam-mm 6.35 --page letter
  lowpoly fabricate art.json --as embroidery --width-mm 120 --hoop 5x7 --outline satin
  lowpoly fabricate art.json --as crochet --width-mm 600 --image photo.jpg
"""

EPILOG_PALETTES = """\
examples:
  lowpoly palettes
"""


class _Parser(argparse.ArgumentParser):
    """argparse that reports a usage error on one line (no usage block), exit status 2."""

    def error(self, message):
        sys.stderr.write(f"{self.prog}: error: {message} (see {self.prog} --help)\n")
        sys.exit(2)


def _positive_int(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    return v


def _option_flags(parser: argparse.ArgumentParser, entries, label: str, convert=None) -> dict[str, list[str]]:
    """Add the `Option`s of every registry entry (a method or a fabrication kind) as flags, one group per
    entry labelled `label` + name; a flag shared by several entries is added once. Returns
    {dest: [entry names]}, so a flag given for the wrong entry can be reported."""
    owners: dict[str, list[str]] = {}
    seen: set[str] = set()
    for e in entries:
        group = parser.add_argument_group(f"{label}{e.name}")
        for o in e.options:
            owners.setdefault(o.dest, []).append(e.name)
            if o.flag in seen:
                continue
            seen.add(o.flag)
            kw = dict(dest=o.dest, default=None, help=f"{o.help} (default: {o.default})")
            if o.action:
                kw["action"] = o.action
            else:
                kw.update(type=convert(o.type) if convert else o.type, metavar=o.metavar, choices=o.choices)
            group.add_argument(o.flag, **kw)
    return owners


def _chosen_options(args, entry, lookup, switch: str) -> dict:
    """The registry options the user gave (see `_option_flags`), as keyword arguments for `entry`; a flag
    that belongs to another method or kind is an InputError naming its owners."""
    mine = {o.dest for o in entry.options}
    options = {}
    for dest, owners in args.owners.items():
        value = getattr(args, dest, None)
        if value is None:  # not given (every registry flag defaults to None; a store_false flag gives False)
            continue
        if dest not in mine:
            flag = next(o.flag for n in owners for o in lookup(n).options if o.dest == dest)
            raise InputError(f"{flag} is an option of {switch} {' or '.join(owners)}, not of {entry.name}")
        options[dest] = value
    return options


def _method_flags(parser: argparse.ArgumentParser) -> dict[str, list[str]]:
    """Add every registered method's options; return {dest: [method names]}."""
    from .methods import METHODS

    return _option_flags(parser, METHODS.values(), "options of --method ")


def _add_stylize(sub) -> None:
    p = sub.add_parser(
        "stylize",
        help="turn an image into low-poly art (SVG, PNG or JSON)",
        description="Turn an image into a valid low-poly mesh with exactly --faces triangles.",
        epilog=EPILOG_STYLIZE,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "input",
        help="image file (JPEG, PNG, TIFF, ...), - for stdin, or example:NAME (astronaut, chelsea, coffee, "
        "rocket, camera)",
    )
    p.add_argument(
        "-o",
        "--output",
        action="append",
        required=True,
        metavar="OUT",
        help="output file; its extension picks the format (.svg .png .json); - writes to stdout "
        "(with --format); repeat for several",
    )
    p.add_argument("--format", choices=("svg", "png", "json"), default=None, help="the format of -o -")
    _stylize_flags(p)
    p.set_defaults(func=_cmd_stylize, owners=_method_flags(p))


def _stylize_flags(p) -> None:
    """Every stylize option after the input and the outputs (`lowpoly batch` takes them all too)."""
    from .color.faces import STATS
    from .methods import METHODS
    from .pipeline import COLOR_MODES
    from .plan import DETAIL

    p.add_argument(
        "--method",
        default="alps",
        help="; ".join(f"{m.name}: {m.summary}" for m in METHODS.values())
        + " (default: alps, the best art; delaunay is the fast baseline)",
    )
    p.add_argument(
        "--faces",
        type=_positive_int,
        default=None,
        metavar="F",
        help=f"exact triangle count (default {DEFAULT_FACES})",
    )
    p.add_argument(
        "--palette",
        default=None,
        metavar="P",
        help="built-in name (see `lowpoly palettes`), hex list '#rrggbb,...', a .hex/.gpl/.json file, "
        "or auto:K (k-means); default: the image's own colors",
    )
    p.add_argument(
        "--colors",
        choices=COLOR_MODES,
        default=None,
        help="argmax: exact palette colors; softmax: palette mixes; mean: no palette; plan: the color "
        "plan's color per face (any method) (default: argmax with a palette, else mean)",
    )
    p.add_argument(
        "--detail",
        type=float,
        default=DETAIL,
        metavar="D",
        help="color plan: 0 = few bold regions ... 1 = many small ones (default %(default)s)",
    )
    p.add_argument(
        "--subject",
        default=None,
        metavar="MASK",
        help="color plan: grayscale image of the subject (white = subject, black = background, "
        "gray = let the program decide), for photos where the automatic estimate is wrong",
    )
    p.add_argument("--plan-out", default=None, metavar="PNG", help="also write the color plan as a PNG")
    p.add_argument(
        "--stat",
        choices=STATS,
        default=None,
        help="how a face reads its color: mean, or the 40-60%% lightness band (default: per method)",
    )
    p.add_argument(
        "--seed", type=_positive_int, default=0, help="random seed; same seed, same output (default 0)"
    )
    p.add_argument(
        "--size",
        type=_positive_int,
        default=DEFAULT_SIZE,
        metavar="PX",
        help=f"work with the longer side at most PX pixels; output keeps the input's size (default {DEFAULT_SIZE})",
    )
    p.add_argument(
        "--no-palette-match",
        dest="palette_match",
        action="store_false",
        help="match colors to the palette by plain nearest Oklab color, without first stretching the "
        "image's lightness range onto the palette's",
    )
    _output_flags(p)


def _output_flags(p) -> None:
    """The stylize options of the output files (SVG, PNG, fabrication) and the progress bar."""
    p.add_argument(
        "--no-seams-fix",
        dest="seams",
        action="store_false",
        help="SVG: the exact triangles only, without the seam underlay (for cutting machines)",
    )
    p.add_argument("--png-width", type=_positive_int, default=None, metavar="PX", help="PNG output width")
    p.add_argument(
        "--svg-width-mm",
        type=float,
        default=None,
        metavar="MM",
        help="SVG: print size, width and height in millimetres (default: the image's size in px)",
    )
    p.add_argument(
        "--fabricate",
        default=None,
        metavar="KIND",
        help="also write fabrication files (mosaic, stencil, patchwork, embroidery, crochet) into "
        "OUT-KIND/ beside the first output; needs --width-mm",
    )
    p.add_argument("--width-mm", type=float, default=None, metavar="W", help="physical width for --fabricate")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress bar")


def _cmd_stylize(args) -> int:
    from . import export, streams
    from .methods import get_method
    from .pipeline import stylize

    outs = args.output
    streams.check_outputs(outs, args.format)
    if args.svg_width_mm is not None:
        from .fabricate import check_width

        check_width(args.svg_width_mm)
    if args.png_width is not None:
        from .export.png import check_size

        check_size(width=args.png_width)
    method = get_method(args.method)
    options = _chosen_options(args, method, get_method, "--method")
    fab_dir = _fabricate_target(args)
    faces = args.faces
    if faces is None and not (method.faces_optional and options):
        faces = DEFAULT_FACES
    progress = not args.quiet and sys.stderr.isatty()
    image = streams.read_input(args.input)
    own = {k: getattr(args, k) for k in STYLIZE_PARAMETERS} | {"faces": faces}  # by the flags' dests
    mesh = stylize(image, **own, progress=progress, plan_out=args.plan_out, **options)
    if outs == [streams.STDIO]:
        export.save(
            mesh,
            streams.target(streams.STDIO),
            format=args.format,
            seams=args.seams,
            width=args.png_width,
            width_mm=args.svg_width_mm,
        )
    else:  # files and the fabrication folder: all or nothing (the folder is made before the files land)

        def fabricate_folder():
            from .fabricate import fabricate

            _warn(fabricate(mesh, args.fabricate, args.width_mm, fab_dir, image=image))

        then = fabricate_folder if fab_dir is not None else None
        export.save_all(
            mesh, outs, then=then, seams=args.seams, width=args.png_width, width_mm=args.svg_width_mm
        )
    if fab_dir is not None:
        outs = [*outs, f"{fab_dir}/"]
    if not args.quiet:
        print(f"{mesh.n_faces} faces -> {', '.join(outs)}", file=sys.stderr)
    return 0


def _fabricate_target(args):
    """Check --fabricate/--width-mm before any work; the folder is OUT-KIND beside the first output."""
    if args.fabricate is None and args.width_mm is None:
        return None
    from pathlib import Path

    from .fabricate import check_out_dir, check_width, get_kind

    if args.fabricate is None:
        raise InputError("--width-mm is for --fabricate KIND; add --fabricate mosaic (or stencil, ...)")
    get_kind(args.fabricate)
    if args.width_mm is None:
        raise InputError(f"--fabricate {args.fabricate} needs the physical width: add --width-mm W (in mm)")
    check_width(args.width_mm)
    if args.output[0] == "-":
        raise InputError(
            "--fabricate names its folder after the first output: give a file first (-o art.svg)"
        )
    first = Path(args.output[0])
    return check_out_dir(first.with_name(f"{first.stem}-{args.fabricate}"))


def _kind_flags(parser: argparse.ArgumentParser) -> dict[str, list[str]]:
    """Add every fabrication kind's options; return {dest: [kind names]}."""
    from .fabricate import KINDS

    return _option_flags(parser, KINDS.values(), "options of --as ", _argtype)


def _argtype(convert):
    """argparse shows an InputError from a type converter as its own message, not 'invalid value'."""
    if convert in (None, str, float, int):
        return convert

    def wrapped(text):
        try:
            return convert(text)
        except InputError as e:
            raise argparse.ArgumentTypeError(to_flags(str(e))) from None

    wrapped.__name__ = getattr(convert, "__name__", "value")
    return wrapped


def _add_fabricate(sub) -> None:
    from .fabricate import KINDS

    p = sub.add_parser(
        "fabricate",
        help="files for making it: mosaic, stencil, patchwork, embroidery, crochet",
        description="Turn a mesh (.json, or any SVG of triangles) into fabrication files at a physical size. "
        "Kinds: " + "; ".join(f"{k.name}: {k.summary}" for k in KINDS.values()) + ".",
        epilog=EPILOG_FABRICATE,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("mesh", help="a .json or .svg mesh (from lowpoly stylize, or any SVG of triangles)")
    p.add_argument("--as", dest="kind", required=True, metavar="KIND", help=", ".join(KINDS))
    p.add_argument(
        "--width-mm",
        type=float,
        required=True,
        metavar="W",
        help="physical width in millimetres; the height follows the mesh's aspect ratio",
    )
    p.add_argument(
        "-o",
        "--output",
        default=None,
        metavar="OUT_DIR",
        help="folder for the files (default: MESH-KIND beside the mesh)",
    )
    p.add_argument(
        "--image",
        default=None,
        metavar="IMG",
        help="crochet: the source image, for the tapestry comparison (default: the mesh)",
    )
    p.add_argument("-q", "--quiet", action="store_true", help="no summary on stderr")
    p.set_defaults(func=_cmd_fabricate, owners=_kind_flags(p))


def _cmd_fabricate(args) -> int:
    from pathlib import Path

    from .export import load
    from .fabricate import check_out_dir, check_width, fabricate, get_kind

    kind = get_kind(args.kind)
    check_width(args.width_mm)
    src = Path(args.mesh)
    out = check_out_dir(args.output or src.with_name(f"{src.stem}-{kind.name}"))
    options = _chosen_options(args, kind, get_kind, "--as")
    if args.image is not None and kind.name != "crochet":
        raise InputError(f"--image is an option of --as crochet, not of {kind.name}")
    mesh = load(src)
    report = fabricate(mesh, kind.name, args.width_mm, out, image=args.image, **options)
    _warn(report)
    if not args.quiet:
        skip = {"kind", "files", "bill_of_materials", "sheets", "fabrics", "fill_paths_per_color", "threads"}
        flat = {k: v for k, v in report.items() if k not in skip and not isinstance(v, (list, dict))}
        summary = ", ".join(f"{k} {v}" for k, v in flat.items())
        print(f"{kind.name}: {summary} -> {out}/ ({len(report['files'])} files)", file=sys.stderr)
    return 0


def _warn(report: dict) -> None:
    """A fabrication report's warnings (no hoop fits, pieces too small to crochet, …), one line each."""
    for w in report.get("warnings", []):
        print(f"lowpoly: warning: {w}", file=sys.stderr)


def _add_palettes(sub) -> None:
    p = sub.add_parser(
        "palettes",
        help="list the built-in palettes",
        epilog=EPILOG_PALETTES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.set_defaults(func=_cmd_palettes)


def _swatch(hx: str, color: bool) -> str:
    if not color:
        return hx
    from .color.palette import hex_bytes

    r, g, b = hex_bytes(hx).tolist()
    return f"\x1b[48;2;{r};{g};{b}m   \x1b[0m"


def _cmd_palettes(args) -> int:
    from .color.palette import builtin_palettes

    color = sys.stdout.isatty() and not os.environ.get("NO_COLOR")
    pals = builtin_palettes()
    width = max(len(n) for n in pals)
    for name, pal in pals.items():
        sw = "".join(_swatch(h, color) for h in pal.hex) if color else " ".join(pal.hex)
        print(f"{name:<{width}}  {len(pal):>2}  {sw}")
    return 0


def _add_info(sub) -> None:
    p = sub.add_parser(
        "info",
        help="faces, triangle quality, colors and validity of a mesh file",
        epilog=EPILOG_INFO,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("file", help="a .json or .svg mesh, or - for stdin")
    p.add_argument(
        "--json", action="store_true", help="the report as JSON (schema: docs/formats.md, versioned)"
    )
    p.set_defaults(func=_cmd_info)


def _cmd_info(args) -> int:
    import json

    from .export import load
    from .info import info_dict, info_lines
    from .streams import read_input

    mesh = load(read_input(args.file))
    if args.json:
        print(json.dumps(info_dict(mesh, None if args.file == "-" else args.file), indent=1))
    else:
        print("\n".join(info_lines(mesh)))
    return 0


EPILOG_COMPARE = """\
examples:
  lowpoly compare example:astronaut --methods delaunay,lawonn -o sheet.png
  lowpoly compare photo.jpg --methods delaunay,thinning,artistic,alps,gh98,lawonn --faces 512 --palette borkfest -o sheet.png
  LOWPOLY_CLIP_MODEL=models/clip-vit-l14 lowpoly compare photo.jpg --methods delaunay,lawonn -o sheet.png
"""


def _add_compare(sub) -> None:
    p = sub.add_parser(
        "compare",
        help="run several methods on one image: a contact sheet with their metrics",
        description="Run several methods on one image and write a contact sheet (input + each "
        "result with faces, fairness, SA<10, overlaps, PSNR, SSIM, Oklab dE, time under it).",
        epilog=EPILOG_COMPARE,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("input", help="image file or example:NAME")
    p.add_argument(
        "--methods",
        default="delaunay,lawonn",
        help="comma-separated registered methods (default: delaunay,lawonn)",
    )
    p.add_argument(
        "-o", "--output", required=True, metavar="SHEET", help="contact sheet (.png .jpg .pdf .svg)"
    )
    p.add_argument(
        "--faces",
        type=_positive_int,
        default=DEFAULT_FACES,
        metavar="F",
        help="exact triangle count (default %(default)s)",
    )
    p.add_argument(
        "--palette", default=None, metavar="P", help="palette as in `lowpoly stylize` (default: none)"
    )
    p.add_argument("--colors", choices=("argmax", "softmax", "mean"), default=None, help="color mode")
    p.add_argument("--seed", type=_positive_int, default=0, help="random seed (default 0)")
    p.add_argument(
        "--size",
        type=_positive_int,
        default=DEFAULT_SIZE,
        metavar="PX",
        help="working size (default %(default)s)",
    )
    p.add_argument(
        "--clip-model",
        default=None,
        metavar="DIR",
        help="local CLIP folder for CLIPScore (or env LOWPOLY_CLIP_MODEL); never downloaded",
    )
    p.add_argument(
        "--aesthetic-model",
        default=None,
        metavar="PTH",
        help="local LAION aesthetic predictor .pth (or env LOWPOLY_AESTHETIC_MODEL)",
    )
    p.add_argument("--prompt", default=None, help="text for a text-image CLIPScore (needs --clip-model)")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress output")
    p.set_defaults(func=_cmd_compare)


def _cmd_compare(args) -> int:
    from pathlib import Path

    from .compare import SHEET_FORMATS, check_matplotlib, check_methods, compare, contact_sheet
    from .export import check_writable
    from .image import load_image
    from .semantic import Scorer

    check_matplotlib()
    if Path(args.output).suffix.lower() not in SHEET_FORMATS:
        raise InputError(f"contact sheet {args.output!r}: use one of {', '.join(SHEET_FORMATS)}")
    check_writable(args.output)
    names = check_methods(args.methods.split(","))
    img = load_image(args.input)
    scorer, skipped = Scorer.from_paths(args.clip_model, args.aesthetic_model)
    if args.prompt and scorer is None:
        raise InputError("--prompt needs a local CLIP model: give --clip-model DIR or set LOWPOLY_CLIP_MODEL")
    if not args.quiet:
        for line in skipped:
            print(line, file=sys.stderr)
    rows = compare(
        img,
        names,
        faces=args.faces,
        palette=args.palette,
        colors=args.colors,
        seed=args.seed,
        size=args.size,
        scorer=scorer,
        prompt=args.prompt,
    )
    title = f"{Path(str(args.input)).name} · F = {args.faces}" + (
        f" · palette {args.palette}" if args.palette else ""
    )
    contact_sheet(img, rows, args.output, title=title)
    if not args.quiet:
        for r in rows:
            print(
                f"{r['method']:<10} {r['seconds']:7.2f} s  fairness {r['fairness']:.3f}  SA<10 {r['sa10']:5.1f} %  "
                f"overlaps {r['overlaps']}  PSNR {r['psnr']:.2f}  SSIM {r['ssim']:.3f}  dE {r['delta_e']:.2f}",
                file=sys.stderr,
            )
        print(f"-> {args.output}", file=sys.stderr)
    return 0


def _add_batch(sub) -> None:
    from .batching.command import add_parser

    add_parser(sub, _stylize_flags, _method_flags)


def _add_generate(sub) -> None:
    from .generate import add_parser

    add_parser(sub)


def _add_serve(sub) -> None:
    from .serve.command import add_parser

    add_parser(sub)


COMMANDS = [
    _add_stylize,
    _add_generate,
    _add_palettes,
    _add_info,
    _add_fabricate,
    _add_compare,
    _add_batch,
    _add_serve,
]


def build_parser() -> argparse.ArgumentParser:
    from . import __version__

    parser = _Parser(
        prog="lowpoly",
        description="Images to valid, palette-constrained low-poly vector art.",
        epilog=textwrap.dedent(EPILOG_STYLIZE),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"lowpoly {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for add in COMMANDS:
        add(sub)
    return parser


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv == ["--version"]:  # answered before the parser imports every method's module
        from . import __version__

        print(f"lowpoly {__version__}")
        return 0
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        status = args.func(args)
        sys.stdout.flush()  # a closed pipe raises here, inside the handler below, not at exit
        return status
    except InputError as e:  # the Python API names parameters (`steps`); the CLI names their flags
        sys.stderr.write(f"lowpoly: error: {to_flags(str(e))}\n")
        return 2
    except BrokenPipeError:  # the reader of our stdout went away (`lowpoly palettes | head -1`)
        from .streams import quiet_broken_pipe

        return quiet_broken_pipe()
    except KeyboardInterrupt:
        sys.stderr.write("lowpoly: interrupted\n")
        return 130
    except MemoryError:
        sys.stderr.write("lowpoly: error: out of memory; try a smaller --size or fewer --faces\n")
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
