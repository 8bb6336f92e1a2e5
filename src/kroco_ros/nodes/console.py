"""`kroco console`: the teaching console, a terminal screen for the person at the robot.

Every skill label appears as a row as it arrives (time, window, skill, confidence, the
next two candidates, the truth when annotations are published, the receipt); a label the
model is unsure of is marked. The teacher moves with the arrow keys and answers with one
key: `a` (or Enter) accepts the label, `1`..`8` pick the right skill (in the contract's
order, shown on screen). While a contact goes on its row shows the skill so far, as the
classifier's provisional labels say it (`press? 40 %`: how far into a typical press the
contact is), updated in place until the final label replaces it; the teacher may answer
it then already (the classifier holds the answer until the window closes and receipts it
for the closed window). Each answer is a SkillCorrection; the classifier's receipt
(stored, refused and why, the first model version that includes it) shows in the row and
in the log, and the header shows the model version of the latest label.

`ConsoleApp` knows nothing of ROS: it takes rows through `add_label`, `add_annotation` and
`add_receipt` and sends through the `send(window_id, skill) -> stamp_ns` it is given.
`RosBridge` connects it to a running graph (its own context and executor thread).
"""

from __future__ import annotations

import contextlib
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import ClassVar

from textual.app import App, ComposeResult
from textual.binding import Binding, BindingType
from textual.containers import Grid, Horizontal
from textual.coordinate import Coordinate
from textual.widgets import Button, DataTable, Footer, Header, RichLog, Static

from ..core.recognition.receipt import IN_MODEL, RETRAIN_FAILED, Receipt
from ..core.recognition.scoring import Annotation, most_overlapping, overlap
from ..core.skills import SKILLS
from .console_force import ForcePanel, ForceTraces

#: Labels below this confidence are questions to the teacher until the classifier says
#: its model's own threshold (GetModelInfo.ask_below), unless `--low` sets one.
LOW_CONFIDENCE = 0.6
#: How often the force panel takes what the graph added [s].
FORCE_REFRESH_S = 0.2


@dataclass
class LabelRow:
    window_id: int
    start: float  # [s] window start (header time of its first sample)
    end: float
    skill: str
    confidence: float
    candidates: list[tuple[str, float]]  # best first, the label's skill included
    model_version: int
    unfamiliar: bool = False
    provisional: bool = False  # the window is still open: its skill so far
    progress: float = 1.0  # how far into a typical window of the skill (1: a final label)


# Fixed widths: rows arrive one by one and must not reflow the table (a refusal's whole
# reason is in the log below the table).
_WIDTHS = {
    'time': 8,
    'window': 10,
    'skill': 22,
    'conf': 11,
    'receipt': 32,
    'next candidates': 24,
    'truth': 16,
}
_COLUMNS = tuple(_WIDTHS)


class ConsoleApp(App):
    TITLE = 'kroco console'
    CSS = """
    #main { height: 1fr; }
    DataTable { height: 1fr; width: 1fr; }
    #keys { height: 1; color: $text-muted; }
    #answers { grid-size: 5; grid-gutter: 0 1; height: 6; padding: 0 1; }
    #answers Button { width: 1fr; min-width: 6; }
    RichLog { height: 7; border-top: solid $primary; }
    Screen.-narrow #main { layout: vertical; }
    Screen.-narrow ForcePanel {
        width: 1fr; height: 7; border-left: none; border-top: solid $primary;
    }
    Screen.-narrow #answers { grid-size: 3; height: 9; }
    """
    #: A tablet held upright (fewer than 120 cells): the force panel under the table, the
    #: buttons in three rows, so that every skill's name fits on its button.
    HORIZONTAL_BREAKPOINTS = [(0, '-narrow'), (120, '-wide')]  # noqa: RUF012 (textual's)
    BINDINGS: ClassVar[list[BindingType]] = [
        Binding('a', 'accept', 'accept'),
        Binding('enter', 'accept', 'accept', show=False),
        *[
            Binding(str(i + 1), f'pick({i})', s, show=False, key_display=str(i + 1))
            for i, s in enumerate(SKILLS)
        ],
        Binding('q', 'quit', 'quit'),
    ]

    def __init__(
        self,
        send: Callable[[int, str], int],
        low_confidence: float | None = None,
        on_ready: Callable[[ConsoleApp], None] | None = None,
        clock: Callable[[float], str] = lambda t: time.strftime('%H:%M:%S', time.localtime(t)),
    ):
        super().__init__()
        self.send = send
        self.on_ready = on_ready
        self.low_confidence = low_confidence  # the teacher's own threshold, if given
        self.ask_below = LOW_CONFIDENCE if low_confidence is None else low_confidence
        self.clock = clock
        self.labels: dict[int, LabelRow] = {}
        self.receipts: list[Receipt] = []
        self.annotations: list[Annotation] = []
        self.model_version = 0
        self.follow = True  # the cursor stays on the newest label until the teacher moves
        self.traces = ForceTraces()
        self._force_shown = -1  # the traces' version on screen
        self.asked: set[int] = set()  # windows whose final label is a question
        self.answered: set[int] = set()  # windows the teacher answered

    def compose(self) -> ComposeResult:
        yield Header()
        yield Static(
            'a/Enter accept   ' + '  '.join(f'{i + 1} {s}' for i, s in enumerate(SKILLS)),
            id='keys',
        )
        table: DataTable[str] = DataTable(cursor_type='row', zebra_stripes=True)
        with Horizontal(id='main'):
            yield table
            yield ForcePanel()
        # One tap answers the highlighted label (a tablet's touch is a click): accept it,
        # or the right skill. They take no focus: the keys keep working after a tap.
        with Grid(id='answers'):
            for b in (
                Button('accept', id='accept', variant='success'),
                *[Button(f'{i + 1} {s}', id=f'pick-{i}') for i, s in enumerate(SKILLS)],
            ):
                b.can_focus = False
                yield b
        yield RichLog(markup=True, wrap=True)
        yield Footer()

    def on_mount(self) -> None:
        table = self.query_one(DataTable)
        for c in _COLUMNS:
            table.add_column(c, key=c, width=_WIDTHS[c])
        table.focus()  # the arrow keys move through the labels
        self.set_interval(FORCE_REFRESH_S, self._follow_force)
        self._title()
        if self.on_ready is not None:
            self.on_ready(self)  # e.g. connect to the graph once rows can be shown

    # -- what arrives -------------------------------------------------------------------
    def add_label(self, row: LabelRow) -> None:
        table = self.query_one(DataTable)
        self.labels[row.window_id] = row
        self.model_version = max(self.model_version, row.model_version)
        # A question (the model is unsure): below the ask threshold. Unfamiliar windows
        # (unlike any training window) are marked too: `new`.
        low = row.confidence < self.ask_below
        conf = f'{row.confidence:.2f}' + (' ?' if low else '') + (' new' if row.unfamiliar else '')
        # A question stands out also on the highlighted row (whose colours are the cursor's):
        # `? skill` for a low confidence, `* skill` for an unfamiliar window.
        skill = (
            f'[b red]? {row.skill}[/]'
            if low
            else (f'[b yellow]* {row.skill}[/]' if row.unfamiliar else row.skill)
        )
        if (low or row.unfamiliar) and not row.provisional:
            self.asked.add(row.window_id)
        else:
            self.asked.discard(row.window_id)
        if row.provisional:  # the skill so far, replaced by the final label on this row
            conf = f'[dim]{row.confidence:.2f} ...[/]'
            skill = f'[i]{row.skill}? {round(100 * row.progress)} %[/]'
        elif low:
            conf = f'[red]{conf}[/]'
        nxt = ', '.join(f'{s} {p:.2f}' for s, p in row.candidates[1:3])
        key = str(row.window_id)
        cells = dict(zip(_COLUMNS, (self.clock(row.start), key, skill, conf, '')))
        cells.update({'next candidates': nxt, 'truth': self._truth(row)})
        if key in table.rows:  # the same window again: in place, an answer sent stays shown
            for c, v in cells.items():
                if c != 'receipt':
                    table.update_cell(key, c, v)
        else:
            table.add_row(*(cells[c] for c in _COLUMNS), key=key)
        if self.follow:
            table.move_cursor(row=table.row_count - 1)
        self._title()

    def add_window_force(
        self, window_id: int, first: int, force, t_last: float, is_open: bool
    ) -> None:
        """A contact window's message (an open update or the closed window): its forces
        extend the window's |F| trace in the force panel."""
        self.traces.add(window_id, first, force, t_last, is_open)
        self._show_force()

    def _show_force(self) -> None:
        # The newest contact while the cursor follows it; the highlighted label's otherwise.
        row = None if self.follow else self._selected()
        wid = self.traces.latest if row is None else row.window_id
        self._force_shown = self.traces.version
        self.query_one(ForcePanel).show(wid, self.traces.get(wid))

    def _follow_force(self) -> None:
        """What the graph's thread added to `traces` (RosBridge), shown a few times a
        second: a window's updates never wait for the screen."""
        if self.traces.version != self._force_shown:
            self._show_force()

    def set_ask_below(self, threshold: float) -> None:
        """The model's ask threshold, as the classifier says it; the teacher's `--low`
        stays if given. A model without one (0) keeps the default."""
        if self.low_confidence is None and threshold > 0.0:
            self.ask_below = threshold
            self.query_one(RichLog).write(f'labels below confidence {threshold:.2f} are questions')

    def add_annotation(self, start: float, end: float, skill: str) -> None:
        ann = Annotation(-1, skill, start, end)  # the console shows no demo ids
        self.annotations.append(ann)
        table = self.query_one(DataTable)
        for wid, row in self.labels.items():
            if overlap(ann, row) > 0:
                table.update_cell(str(wid), 'truth', self._truth(row))

    def add_receipt(self, r: Receipt) -> None:
        self.receipts.append(r)
        log = self.query_one(RichLog)
        what = 'withdrawn' if r.withdraw else ('accepted' if r.confirmed else r.skill)
        if r.status == IN_MODEL:
            text = f'{what}: in model v{r.model_version}'
            log.write(f'window {r.window_id}: {what}: [green]in model version {r.model_version}[/]')
        elif r.status == RETRAIN_FAILED:
            text = f'{what}: stored, not learnt'
            log.write(f'window {r.window_id}: {what}: [b red]retraining failed[/]: {r.reason}')
        elif r.stored:
            text = f'{what}: stored'
            verb = (
                'withdrawn'
                if r.withdraw
                else ('accepted' if r.confirmed else f'corrected to {r.skill}')
            )
            log.write(f'window {r.window_id}: {verb}: [green]stored[/]')
        else:
            text = f'refused: {r.reason}'
            log.write(f'window {r.window_id}: {r.skill}: [b red]refused[/]: {r.reason}')
        key = str(r.window_id)
        table = self.query_one(DataTable)
        if key in table.rows:
            ok = r.stored and r.status != RETRAIN_FAILED
            table.update_cell(key, 'receipt', f'[green]{text}[/]' if ok else f'[red]{text}[/]')

    # -- what the teacher does ----------------------------------------------------------
    def on_data_table_row_highlighted(self, event: DataTable.RowHighlighted) -> None:
        table = self.query_one(DataTable)
        self.follow = event.cursor_row >= table.row_count - 1
        self._show_force()

    def on_button_pressed(self, event: Button.Pressed) -> None:
        if event.button.id == 'accept':
            self.action_accept()
        elif event.button.id is not None and event.button.id.startswith('pick-'):
            self.action_pick(int(event.button.id.removeprefix('pick-')))

    def _selected(self) -> LabelRow | None:
        table = self.query_one(DataTable)
        if table.row_count == 0:
            return None
        key = table.coordinate_to_cell_key(Coordinate(table.cursor_row, 0)).row_key.value
        return self.labels.get(int(key)) if key is not None else None

    def action_accept(self) -> None:
        row = self._selected()
        if row is not None:
            self._answer(row, row.skill)

    def action_pick(self, i: int) -> None:
        row = self._selected()
        if row is not None:
            self._answer(row, SKILLS[i])

    def _answer(self, row: LabelRow, skill: str) -> None:
        self.send(row.window_id, skill)
        self.answered.add(row.window_id)
        self._title()
        held = ', held' if row.provisional else ''
        self.query_one(DataTable).update_cell(str(row.window_id), 'receipt', f'{skill}: sent{held}')
        if held:
            self.query_one(RichLog).write(
                f'window {row.window_id}: {skill}: sent while the contact goes on; '
                'the classifier answers once it closes'
            )

    # -- helpers ------------------------------------------------------------------------
    def _truth(self, row: LabelRow) -> str:
        ann = most_overlapping(row, self.annotations)
        if ann is None:
            return ''
        return ann.skill if ann.skill == row.skill else f'[yellow]{ann.skill}[/]'

    def _title(self) -> None:
        n = len(self.asked - self.answered)
        asked = f'   {n} question{"s" * (n != 1)} open' if n else ''
        self.sub_title = f'model version {self.model_version}   {len(self.labels)} labels{asked}'


class RosBridge:
    """The console's link to a running graph: skill labels, annotations and receipts in,
    corrections out. Its own rclpy context and executor thread; callbacks hand every
    message to the app through `call_from_thread`."""

    def __init__(self, app: ConsoleApp, namespace: str = '', args=None):
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

        from kroco_msgs.msg import (
            ContactWindow,
            SkillAnnotation,
            SkillCorrection,
            SkillCorrectionReceipt,
            SkillLabel,
        )

        from ..messages.qos import ALL_KEPT, BURST_QOS
        from ..messages.topics import (
            ANNOTATIONS,
            CONTACT_WINDOWS,
            SKILL_CORRECTION_RECEIPTS,
            SKILL_CORRECTIONS,
            SKILL_LABELS,
        )

        self.app = app
        self.ctx = Context()
        rclpy.init(args=args, context=self.ctx)
        self.node = rclpy.create_node('kroco_console', namespace=namespace, context=self.ctx)
        self._SkillCorrection = SkillCorrection
        self.pub = self.node.create_publisher(SkillCorrection, SKILL_CORRECTIONS, ALL_KEPT)
        self.node.create_subscription(SkillLabel, SKILL_LABELS, self._on_label, BURST_QOS)
        self.node.create_subscription(SkillAnnotation, ANNOTATIONS, self._on_annotation, 100)
        self.node.create_subscription(
            SkillCorrectionReceipt, SKILL_CORRECTION_RECEIPTS, self._on_receipt, ALL_KEPT
        )
        # The force panel's trace: best effort, so the segmenter never waits for the view.
        view = QoSProfile(
            history=HistoryPolicy.KEEP_LAST, depth=100, reliability=ReliabilityPolicy.BEST_EFFORT
        )
        self.node.create_subscription(ContactWindow, CONTACT_WINDOWS, self._on_window, view)
        from .model_info import ask_when_known

        ask_when_known(self.node, lambda t: self.app.call_from_thread(self.app.set_ask_below, t))
        self.executor = SingleThreadedExecutor(context=self.ctx)
        self.executor.add_node(self.node)
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        from rclpy.executors import ExternalShutdownException

        with contextlib.suppress(ExternalShutdownException):  # the context shut down
            self.executor.spin()

    def send(self, window_id: int, skill: str) -> int:
        msg = self._SkillCorrection(window_id=int(window_id), skill=skill)
        msg.header.stamp = self.node.get_clock().now().to_msg()
        self.pub.publish(msg)
        return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec

    def _on_label(self, m) -> None:
        probs = list(m.probabilities)
        order = sorted(range(len(probs)), key=lambda i: -probs[i])
        row = LabelRow(
            int(m.window_id),
            _sec(m.start),
            _sec(m.end),
            m.skill,
            float(m.confidence),
            [(m.skills[i], float(probs[i])) for i in order],
            int(m.model_version),
            bool(m.unfamiliar),
            bool(m.provisional),
            float(m.progress),
        )
        self.app.call_from_thread(self.app.add_label, row)

    def _on_window(self, m) -> None:
        # Straight into the traces (thread-safe), not through the screen's loop: a window's
        # updates arrive several times a second, the screen takes them on its own timer.
        t_last = float(m.t[-1]) if len(m.t) else 0.0
        self.app.traces.add(int(m.id), int(m.first_sample), m.force, t_last, bool(m.open))

    def _on_annotation(self, m) -> None:
        self.app.call_from_thread(self.app.add_annotation, _sec(m.start), _sec(m.end), m.skill)

    def _on_receipt(self, m) -> None:
        r = Receipt(
            int(m.window_id),
            m.correction_stamp.sec * 1_000_000_000 + m.correction_stamp.nanosec,
            m.skill,
            bool(m.stored),
            bool(m.confirmed),
            m.reason,
            int(m.model_version),
            int(m.status),
            m.teacher,
            bool(m.withdraw),
        )
        self.app.call_from_thread(self.app.add_receipt, r)

    def close(self) -> None:
        self.ctx.try_shutdown()
        self._thread.join(timeout=5)
        self.executor.shutdown()
        self.node.destroy_node()


def _sec(t) -> float:
    return int(t.sec) + int(t.nanosec) * 1e-9
