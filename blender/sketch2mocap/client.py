"""The sketch2mocap server on the loopback: JSON over HTTP with the errors a user can act on."""

import json
import socket
import urllib.error
import urllib.request

# The /api/database "api_version" this add-on speaks (app/server_api.h, kApiVersion).
API_VERSION = 1
TIMEOUT_S = 60


class ServerError(Exception):
    """A message for the user: what went wrong and what to do about it."""


def start_hint(url):
    port = url.rsplit(":", 1)[-1].strip("/") if url.count(":") >= 2 else "8080"
    return ("start one in a terminal with `sketch2mocap serve DATABASE.s2m --port %s` "
            "(make the database with `sketch2mocap index MOCAP_FOLDER -o DATABASE.s2m`), "
            "or set the server's address in the add-on's preferences" % port)


def _request(url, path, body=None, raw=False):
    full = url.rstrip("/") + path
    data = None
    headers = {}
    if body is not None:
        data = json.dumps(body).encode("utf-8")
        headers["Content-Type"] = "application/json"
    req = urllib.request.Request(full, data=data, headers=headers, method="POST" if body is not None else "GET")
    try:
        with urllib.request.urlopen(req, timeout=TIMEOUT_S) as res:
            payload = res.read()
    except urllib.error.HTTPError as e:
        text = e.read().decode("utf-8", "replace")
        try:
            message = json.loads(text)["error"]
        except (ValueError, KeyError, TypeError):
            message = text.strip()[:300] or e.reason
        raise ServerError("The server at %s answered %d: %s" % (url, e.code, message)) from None
    except (urllib.error.URLError, ConnectionError, socket.timeout, OSError) as e:
        reason = getattr(e, "reason", e)
        raise ServerError("No sketch2mocap server at %s (%s): %s" % (url, reason, start_hint(url))) from None
    if raw:
        return payload.decode("utf-8")
    try:
        return json.loads(payload.decode("utf-8"))
    except ValueError:
        raise ServerError("%s%s did not answer JSON: is %s a sketch2mocap server? %s"
                          % (url, path, url, start_hint(url))) from None


def database(url):
    """GET /api/database, after checking that the server speaks this add-on's API version."""
    db = _request(url, "/api/database")
    if not isinstance(db, dict) or "clips" not in db:
        raise ServerError("%s is not a sketch2mocap server (/api/database has no clips): %s" % (url, start_hint(url)))
    version = db.get("api_version")
    if version is None:
        raise ServerError("The sketch2mocap server at %s is older than this add-on (its /api/database has no "
                          "api_version; the add-on needs version %d): rebuild sketch2mocap and restart "
                          "`sketch2mocap serve`" % (url, API_VERSION))
    if version != API_VERSION:
        raise ServerError("The sketch2mocap server at %s speaks API version %s, this add-on version %d: install the "
                          "add-on of the same sketch2mocap release as the server (scripts/blender-addon.sh)"
                          % (url, version, API_VERSION))
    return db


def query(url, body):
    return _request(url, "/api/query", body)


def clip(url, name):
    return _request(url, "/api/clip?name=" + urllib.request.quote(name, safe=""))


def blend_bvh(url, timeline):
    return _request(url, "/api/blend", timeline, raw=True)


def blend_positions(url, timeline):
    return _request(url, "/api/blend?format=json", timeline)


def name_maps(url):
    return _request(url, "/api/name_maps")["maps"]


def rig_map(url, bones):
    """The indexer's own map for an armature no shipped map fits (POST /api/rig_map)."""
    return _request(url, "/api/rig_map", {"bones": bones})
