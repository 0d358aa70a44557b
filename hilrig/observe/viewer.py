"""Which viewer a recording streams to. Kept apart from the recorder so that choosing one
does not import Rerun (a node that records nothing should not pay for it at start-up)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class ViewerSpec:
    """Where to stream besides the file: nothing, a native viewer, a URL, or a local web viewer."""

    kind: str = "none"  # none | spawn | connect | web
    url: str | None = None
    grpc_port: int = 9876
    web_port: int = 9090

    def argv(self) -> list[str]:
        """The same choice, as arguments for a child `hilrig monitor`."""
        if self.kind == "connect":
            return ["--connect", self.url or ""]
        return ["--viewer", self.kind, "--grpc-port", str(self.grpc_port), "--web-port", str(self.web_port)]


def web_url(spec: ViewerSpec) -> str:
    return f"http://127.0.0.1:{spec.web_port}/?url=rerun%2Bhttp://127.0.0.1:{spec.grpc_port}/proxy"
