"""Opening Rerun recordings for a `ViewTarget`: one recording per episode.

A `Viewer` lives for one command. Each episode gets its own recording (application "vlmpc",
recording id = the episode's name), so a viewer lists the episodes of a `vlmpc eval` side by
side, and a file target writes one file per episode when there are several. The web viewer is
served once per process: the first recording starts a gRPC server on localhost and the web
viewer connected to it; later recordings connect to the same server.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from vlmpc.view import require_rerun
from vlmpc.view.layout import blueprint
from vlmpc.view.target import ViewTarget

if TYPE_CHECKING:
    from vlmpc.evaluation.compose import Episode
    from vlmpc.view.logger import RerunStepLogger

__all__ = ["GRPC_PORT", "WEB_PORT", "Viewer", "episode_name"]

WEB_PORT = 9090  # the web viewer's page; its data comes from the gRPC server
GRPC_PORT = 9876  # Rerun's own default


class Viewer:
    """Opens the recordings of one command's episodes.

    Args:
        target: where they go.
        top_k: the candidates whose predicted frames each step shows (see `blueprint`).
        echo: prints where to look (the web viewer's address); None prints nothing.
        several: more than one episode will be opened (a file target then writes one file per
            episode, `ViewTarget.for_episode`).
        figure: the layout shows ``plan/figure`` (recorded runs' per-step PNGs).
        web_port, grpc_port: the ports of a web target (the page; the data it reads).
    """

    def __init__(
        self,
        target: ViewTarget,
        top_k: int = 3,
        echo: Any = print,
        several: bool = False,
        figure: bool = False,
        web_port: int = WEB_PORT,
        grpc_port: int = GRPC_PORT,
    ) -> None:
        self.rr = require_rerun()  # fails first, naming the extra
        self.target = target
        self.top_k = top_k
        self.echo = echo
        self.several = several
        self.figure = figure
        self.web_port = web_port
        self.grpc_port = grpc_port
        self.url: str | None = None  # the gRPC server of a web target, once started
        self.streams: list[Any] = []

    def open(self, name: str) -> Any:
        """A new `rerun.RecordingStream` for the episode ``name``, connected to the target."""
        rr = self.rr
        stream = rr.RecordingStream("vlmpc", recording_id=name)
        stream.send_recording_name(name)
        layout = blueprint(self.top_k, self.figure)
        target = self.target.for_episode(name) if self.several else self.target
        if target.kind == "file":
            assert target.path is not None
            target.path.parent.mkdir(parents=True, exist_ok=True)
            stream.save(target.path, default_blueprint=layout)
        elif target.kind == "native":
            stream.spawn(default_blueprint=layout)
        elif self.url is None:
            self.url = stream.serve_grpc(grpc_port=self.grpc_port, default_blueprint=layout)
            rr.serve_web_viewer(web_port=self.web_port, open_browser=False, connect_to=self.url)
            if self.echo is not None:
                self.echo(f"--view web: the viewer is at {self.page}")
        else:
            stream.connect_grpc(self.url, default_blueprint=layout)
        self.streams.append(stream)
        return stream

    @property
    def page(self) -> str:
        """The web viewer's address (a web target)."""
        return f"http://localhost:{self.web_port}"

    def logger(self, episode: Episode) -> RerunStepLogger:
        """The step observer of ``episode``: a new recording, and the episode's predictor told
        to keep each rollout's videos (the predicted frames come from them)."""
        from vlmpc.view.logger import RerunStepLogger

        episode.recorder.keep = True
        recorder = episode.recorder
        return RerunStepLogger(
            self.open(episode_name(episode)),
            episode.env.action_space,
            videos=lambda: recorder.last_videos,
            goal_image=episode.goal_image,
            top_k=self.top_k,
        )

    def close(self) -> None:
        """Flushes every recording (a file is complete after this)."""
        for stream in self.streams:
            stream.flush()
            if self.target.kind == "file":
                stream.disconnect()
        self.streams.clear()

    def wait(self) -> None:
        """A web target: keeps serving until Ctrl-C (the page needs this process)."""
        if self.target.kind != "web" or self.url is None:
            return
        import time

        if self.echo is not None:
            self.echo(f"serving the recording at {self.page}; Ctrl-C to stop")
        try:
            while True:
                time.sleep(1.0)
        except KeyboardInterrupt:
            pass


def episode_name(episode: Episode) -> str:
    """``<method>/<task>/seed<S>-inst<J>``, the name of its episode file in `vlmpc eval`."""
    c = episode.config
    return f"{c.method}/{c.task}/seed{c.seed}-inst{c.instance}"
