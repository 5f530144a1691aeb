"""The HTML page of a playback: text escaped for HTML, data encoded for inside ``<script>``.

A run's names (the experiment's name from its metadata, the URDF's ``<robot name>``, link names)
are data from files people share. Nothing of them may become markup or script in the page:
text goes through :func:`html.escape`, and the data of the ``<script>`` block through
:func:`script_json`, JSON in which ``<``, ``>``, ``&`` and the line separators U+2028 and U+2029
are written as ``\\u`` escapes, so that no ``</script>``, ``<!--`` or ``]]>`` can appear in it.
"""

from __future__ import annotations

import html
import json
from importlib.resources import files
from typing import Any

#: Characters JSON may carry raw that must not appear raw inside a ``<script>`` element.
_SCRIPT_UNSAFE = {
    "<": "\\u003c",
    ">": "\\u003e",
    "&": "\\u0026",
    "\u2028": "\\u2028",
    "\u2029": "\\u2029",
}
_SCRIPT_TABLE = str.maketrans(_SCRIPT_UNSAFE)


def script_json(value: Any) -> str:
    """``value`` as a JavaScript literal safe inside an HTML ``<script>`` element.

    Strict JSON (no ``NaN``), ASCII only, with ``<``, ``>``, ``&``, U+2028 and U+2029 escaped as
    ``\\u003c`` etc.: ``JSON.parse`` and a JavaScript engine read the same value, and the HTML
    parser sees no tag, comment or entity in it.

    Raises:
        ValueError: If ``value`` holds a non-finite float.
    """
    return json.dumps(value, ensure_ascii=True, allow_nan=False).translate(_SCRIPT_TABLE)


def text(value: object) -> str:
    """``value`` as HTML text (element content or a quoted attribute value)."""
    return html.escape(str(value), quote=True)


def viewer_js() -> str:
    """meshcat's viewer script (shipped with the meshcat package).

    Raises:
        ValueError: If it holds ``</script`` (it would end the element early).
    """
    js = (files("meshcat") / "viewer" / "dist" / "main.min.js").read_text(encoding="utf-8")
    if "</script" in js.lower():  # pragma: no cover - a check on the installed meshcat
        raise ValueError("meshcat's viewer script holds '</script': it cannot be inlined")
    return js


_TEMPLATE = """<!DOCTYPE html>
<html>
<head>
<meta charset="utf-8">
<title>{title}</title>
<style>
  body {{ margin: 0; }}
  #meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}
  #voltarm-caption {{ position: absolute; left: 10px; bottom: 8px; font: 13px sans-serif;
    color: #333; background: rgba(255,255,255,0.7); padding: 3px 6px; }}
</style>
</head>
<body>
<div id="meshcat-pane"></div>
<div id="voltarm-caption">{caption}</div>
<script>
{viewer_js}
</script>
<script>
// voltarm playback: meshcat scene and animation, decoded in order with no server.
// Open with #t=SECONDS to show one instant, paused; #speed=X to change the playback speed.
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
var voltarm = {info};
var commands = {commands};
for (var i = 0; i < commands.length; i++) {{
  var raw = atob(commands[i]);
  var bytes = new Uint8Array(raw.length);
  for (var j = 0; j < raw.length; j++) {{ bytes[j] = raw.charCodeAt(j); }}
  viewer.handle_command_bytearray(bytes);
}}
(function () {{
  var params = new URLSearchParams(window.location.hash.slice(1));
  if (params.has("speed")) {{ viewer.animator.mixer.timeScale = parseFloat(params.get("speed")); }}
  if (params.has("t")) {{
    viewer.animator.pause();
    viewer.animator.seek(parseFloat(params.get("t")) * voltarm.speed);
  }}
}})();
</script>
</body>
</html>
"""


def render(title: str, caption: str, info: dict[str, Any], commands: list[str]) -> str:
    """The playback page.

    Args:
        title: The page title (plain text; escaped here).
        caption: The caption under the scene (plain text; escaped here).
        info: Playback facts the page script reads (``speed``, ...), JSON-encoded here.
        commands: meshcat's packed commands, base64 text each, in order.
    """
    return _TEMPLATE.format(
        title=text(title),
        caption=text(caption),
        viewer_js=viewer_js(),
        info=script_json(info),
        commands=script_json(commands),
    )
