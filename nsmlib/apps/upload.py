"""A visitor's own model in App 1: an uploaded ``.onnx`` or ``.pt`` file read by the safe
readers, with caps on its size.

The file's bytes never run: ONNX files are parsed as protocol buffers
(:func:`nsmlib.io.read_onnx`, external data refused), ``.pt`` / ``.pth`` files are read by
``torch.load(weights_only=True)`` (:func:`nsmlib.io.read_state_dict`: tensors only, no
pickled code).  Caps, each overridable by an environment variable for a server:

* the file: :data:`MAX_UPLOAD_MB` MB (``NSM_UPLOAD_MB``), checked before any parsing;
* the network: :data:`MAX_PARAMETERS` weights and biases (``NSM_UPLOAD_PARAMETERS``) and at
  most :data:`MAX_SIZE` inputs or outputs.

The parameter cap is the readers' own pre-check (:func:`upload_limits`, a
:class:`nsmlib.io.limits.ReadLimits` with the cap both per matrix and in all): the size of every
layer is computed from the declared shapes and refused before it is built, so a file of a few
hundred bytes that declares a huge layer is refused in milliseconds, with flat memory.

The design box of an uploaded model is ``[lower, upper]`` for every input (the *box* field);
it has no simulator, so its presets are its own predictions.
"""

from __future__ import annotations

import os
import re
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import ipywidgets as w
import numpy as np

from nsmlib.apps.settings import row_layout
from nsmlib.errors import InputError
from nsmlib.io import FILE_READERS
from nsmlib.surrogates import Surrogate

#: default cap on an uploaded file, in MB (``NSM_UPLOAD_MB`` overrides); below the server's
#: websocket message limit (10 MiB), which would otherwise drop the connection
MAX_UPLOAD_MB = 5.0
#: default cap on the weights and biases of an uploaded network (``NSM_UPLOAD_PARAMETERS``)
MAX_PARAMETERS = 2_000_000
#: most inputs or outputs of an uploaded network
MAX_SIZE = 1000
SUFFIXES = FILE_READERS  # the readers' registry, live: a reader added in Python is accepted too
PREFIX = "upload: "


def _env_float(name: str, default: float) -> float:
    try:
        v = float(os.environ.get(name, default))
    except ValueError:
        return default
    return v if np.isfinite(v) and v > 0 else default


def upload_cap_bytes() -> int:
    """The file-size cap in bytes (``NSM_UPLOAD_MB``, default :data:`MAX_UPLOAD_MB`)."""
    return int(_env_float("NSM_UPLOAD_MB", MAX_UPLOAD_MB) * 1e6)


def parameter_cap() -> int:
    """The cap on an uploaded network's weights and biases (``NSM_UPLOAD_PARAMETERS``)."""
    return int(_env_float("NSM_UPLOAD_PARAMETERS", MAX_PARAMETERS))


def upload_limits():
    """The readers' caps for an upload: :func:`parameter_cap` weights and biases in all and in
    any one matrix (a :class:`nsmlib.io.limits.ReadLimits`)."""
    from nsmlib.io.limits import ReadLimits, default_limits

    cap = parameter_cap()
    base = default_limits()
    return ReadLimits(
        matrix_entries=min(cap, base.matrix_entries),
        total_entries=min(cap, base.total_entries),
        max_abs_weight=base.max_abs_weight,
        source="NSM_UPLOAD_PARAMETERS",
    )


def parse_box(text: str) -> tuple[float, float]:
    """``"lower, upper"`` as two finite floats with ``lower < upper`` (else InputError)."""
    parts = [p for p in re.split(r"[,\s;]+", str(text).strip()) if p]
    try:
        lo, hi = (float(p) for p in parts)
    except ValueError:
        raise InputError(f"box {text!r}: write two numbers, 'lower, upper'") from None
    if not (np.isfinite(lo) and np.isfinite(hi) and lo < hi):
        raise InputError(f"box {text!r}: need finite numbers with lower < upper")
    return lo, hi


def read_upload(name: str, content: bytes, box: tuple[float, float] = (0.0, 1.0)) -> Surrogate:
    """An uploaded file as a :class:`~nsmlib.surrogates.Surrogate` named ``upload: <stem>``.

    Parameters
    ----------
    name
        The file's name as the browser sent it (its suffix picks the reader).
    content
        The file's bytes.
    box
        ``(lower, upper)`` of every input.

    Raises
    ------
    InputError
        For a file that is too large, of an unknown kind, malformed, or a network over the
        caps; the message says which.
    """
    from nsmlib.io import read_network
    from nsmlib.io.limits import LimitError

    base = Path(str(name)).name
    suffix = Path(base).suffix.lower()
    if suffix not in SUFFIXES:
        raise InputError(f"{base!r}: upload an {', '.join(SUFFIXES)} file")
    cap = upload_cap_bytes()
    if len(content) > cap:
        raise InputError(f"{base!r} is {len(content) / 1e6:.1f} MB; the cap is {cap / 1e6:g} MB")
    if not content:
        raise InputError(f"{base!r} is empty")
    stem = re.sub(r"[^A-Za-z0-9._-]+", "_", Path(base).stem)[:60] or "model"
    limits = upload_limits()
    try:
        if suffix == ".onnx":
            net = read_network(_onnx_model(base, content), name=stem, limits=limits)
        else:
            with tempfile.TemporaryDirectory(prefix="nsm-upload-") as tmp:
                path = Path(tmp) / f"{stem}{suffix}"
                path.write_bytes(content)
                net = read_network(path, name=stem, limits=limits)
    except LimitError as exc:  # refused before the large arrays exist
        raise InputError(
            f"{base!r}: {exc.what} would need {exc.count:,} parameters; the cap is "
            f"{exc.cap:,} (NSM_UPLOAD_PARAMETERS)"
        ) from None
    except InputError as exc:  # the readers' own words (unsupported layer, ...)
        msg = str(exc)
        named = repr(base) in msg or msg.startswith(f"{stem}{suffix}")
        raise InputError(msg if named else f"{base!r}: {msg}") from None
    except Exception as exc:  # a file the parsers choke on
        raise InputError(
            f"{base!r} is not a readable {suffix} model ({type(exc).__name__})"
        ) from None
    n_par = sum(layer.weight.size + layer.bias.size for layer in net.layers)
    if n_par > parameter_cap():
        raise InputError(f"{base!r} has {n_par:,} parameters; the cap is {parameter_cap():,}")
    if max(net.input_size, net.output_size) > MAX_SIZE:
        raise InputError(
            f"{base!r} has {net.input_size} inputs and {net.output_size} outputs; "
            f"at most {MAX_SIZE} each"
        )
    lo, hi = box
    n = net.input_size
    meta = {
        "domain": "uploaded",
        "description": f"uploaded model {base}: no simulator, presets are its own predictions",
        "input_lower": [float(lo)] * n,
        "input_upper": [float(hi)] * n,
        "input_names": [f"x{i}" for i in range(n)],
        "output_axis": list(range(net.output_size)),
        "output_name": "output",
        "output_axis_name": "output index",
    }
    return Surrogate(PREFIX + stem, net, meta)


def _onnx_model(base: str, content: bytes) -> Any:
    """The ``ModelProto`` of an uploaded ONNX file, parsed from its bytes; a model whose
    tensors live in other files (external data), or with functions or subgraphs, is refused:
    on a server those files would be the server's."""
    from nsmlib.io._onnx_proto import may_use_external_data, proto_module

    pb2 = proto_module()
    if pb2 is None:  # pragma: no cover - protobuf layouts this does not know
        import onnx

        pb2 = onnx
    model = pb2.ModelProto()
    try:
        model.ParseFromString(bytes(content))
    except Exception:
        raise InputError(f"{base!r} is not an ONNX file (it does not parse)") from None
    if not len(model.graph.node):
        raise InputError(f"{base!r} holds no ONNX graph")
    if may_use_external_data(model):
        raise InputError(
            f"{base!r} keeps tensors in external files or holds functions or subgraphs; "
            "an upload must be one self-contained file"
        )
    return model


class ModelUpload:
    """The upload row of App 1: a file picker, the box field and a message.

    Parameters
    ----------
    on_model
        Called with the :class:`~nsmlib.surrogates.Surrogate` of a file read successfully.
    guard
        Called first (the app raises there while it solves).
    """

    def __init__(self, on_model: Callable[[Surrogate], None], guard: Callable[[], None]) -> None:
        self.on_model, self.guard = on_model, guard
        cap = upload_cap_bytes() / 1e6
        self.button = w.FileUpload(
            accept=",".join(SUFFIXES),
            multiple=False,
            description="Upload model",
            tooltip=f"your own .onnx or .pt (state dict) ReLU network, at most {cap:g} MB",
            layout=w.Layout(width="160px"),
        )
        self.button.add_class("nsm-upload")
        self.box = w.Text(
            value="0, 1",
            description="box",
            tooltip="lower, upper of every input of the uploaded model",
            layout=w.Layout(width="150px"),
            style={"description_width": "30px"},
        )
        self.box.add_class("nsm-upload-box")
        self.message = w.HTML()
        self.message.add_class("nsm-upload-message")
        self.row = w.HBox([self.button, self.box, self.message], layout=row_layout())
        self.button.observe(self._on_upload, names="value")

    def load(self, name: str, content: bytes) -> Surrogate | None:
        """Read an upload and hand it to the app; ``None`` (and the message) on failure."""
        try:
            self.guard()
            s = read_upload(name, bytes(content), parse_box(self.box.value))
        except Exception as exc:
            self.say(f"{exc}", ok=False)
            return None
        try:
            self.on_model(s)
        except Exception as exc:
            self.say(f"{exc}", ok=False)
            return None
        net = s.network
        self.say(
            f"read {s.name[len(PREFIX) :]}: {net.input_size} → {net.hidden_sizes} → "
            f"{net.output_size} ({net.num_relus} ReLUs)",
            ok=True,
        )
        return s

    def say(self, text: str, ok: bool) -> None:
        import html

        colour = "#2a7" if ok else "#c33"
        self.message.value = (
            f"<span data-ok='{int(ok)}' style='color:{colour}'>{html.escape(text)}</span>"
        )

    def _on_upload(self, change: dict[str, Any]) -> None:
        files = change["new"] or ()
        if not files:
            return
        f = files[0]
        self.load(str(f.get("name", "model")), bytes(f.get("content", b"")))
