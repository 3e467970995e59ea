"""Start ROS 2 node processes from Python and always end them (no rclpy import here).

The ``launch`` packages are not available as wheels, so the graph is started with plain
:mod:`subprocess`: every process gets its own session (process group), its output goes to a
log file, and :meth:`ProcessGroup.stop_all` ends each one by its PID (SIGINT, then SIGTERM,
then SIGKILL), also when the caller fails.

Executables are resolved exactly as ``ros2 run <package> <executable>`` resolves them: the
first ``<prefix>/lib/<package>/<executable>`` over the prefixes of ``AMENT_PREFIX_PATH``.

Forked start (:meth:`ProcessGroup.start_node` with ``fork=True``): the four node kinds of
:data:`FORKABLE` are imported once, in this process, and each node is a ``fork`` of it that
calls the entry point's ``main`` with the argv ``ros2 run`` would give it (its own session,
its own log, the environment it would have had, every other file descriptor closed): seven
processes then pay one import instead of seven (docs/realtime.md, "Start-up"). Only where
nothing wraps the command (``wrap`` is None: one host), and only from a process that has
never initialised rclpy (:func:`fork_allowed`).

A ``ROS_DOMAIN_ID`` is claimed with :func:`claim_domain_id`: an exclusive ``flock`` per
domain, so that two test runs (or a test run and ``./fly``) on one machine never share a
domain, whatever their process ids (DDS processes on one domain see each other's topics).
"""
from __future__ import annotations

import fcntl
import os
import pathlib
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field

LOOPBACK_ENV = {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'}
# (package, executable) -> the module whose main(args) the console script calls (setup.py's
# console_scripts; tests/test_startup.py holds them equal): the nodes a group may fork.
FORKABLE = {
    ('payload_bringup', 'recorder_node'): 'payload_bringup.recorder_node',
    ('payload_controller', 'payload_controller_node'): 'payload_controller.controller_node',
    ('drone_agent', 'drone_agent_node'): 'drone_agent.drone_agent_node',
    ('payload_sim', 'payload_sim_node'): 'payload_sim.sim_node'}
FORK_ENV = 'PAYLOAD_FORK_NODES'   # 0: start every node as its own executable
# Domains handed out by claim_domain_id: 0 is everybody's default; above 101 the DDS ports
# (7400 + 250 x domain + ...) run into Linux's ephemeral port range.
CLAIMABLE_DOMAINS = range(1, 101)
DOMAIN_LOCK_DIR_ENV = 'PAYLOAD_DOMAIN_LOCK_DIR'


class DomainClaim:
    """A claimed ``ROS_DOMAIN_ID``: held (an exclusive ``flock``) until :meth:`release`."""

    def __init__(self, domain_id: int, lock_file) -> None:
        self.domain_id = domain_id
        self._file = lock_file

    def release(self) -> None:
        if self._file is not None:
            self._file.close()  # closing the file drops the lock
            self._file = None

    def __enter__(self) -> 'DomainClaim':
        return self

    def __exit__(self, *exc) -> None:
        self.release()


def claim_domain_id(start: int = 0, lock_dir: str | os.PathLike | None = None) -> DomainClaim:
    """Claim the first free domain of :data:`CLAIMABLE_DOMAINS`, trying from ``start``.

    A domain is held by an exclusive, non-blocking ``flock`` on
    ``<lock_dir>/payload_ros_domain_<id>.lock`` (default: ``$PAYLOAD_DOMAIN_LOCK_DIR`` or
    the temp directory, shared by every user of the machine). The kernel drops the lock when
    the holder closes it or dies, so a crashed run leaves nothing to clean up; node
    processes do not inherit it (``subprocess`` closes other file descriptors).

    Raises
    ------
    RuntimeError
        When every domain is held.
    """
    lock_dir = pathlib.Path(lock_dir or os.environ.get(DOMAIN_LOCK_DIR_ENV)
                            or tempfile.gettempdir())
    ids = list(CLAIMABLE_DOMAINS)
    first = int(start) % len(ids)
    for domain in ids[first:] + ids[:first]:
        lock = open(lock_dir / f'payload_ros_domain_{domain}.lock', 'a')
        try:
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            lock.close()
            continue
        return DomainClaim(domain, lock)
    raise RuntimeError(f'every ROS_DOMAIN_ID in {ids[0]}..{ids[-1]} is held by another run '
                       f'(locks in {lock_dir})')


def resolve_executable(package: str, executable: str, env: dict | None = None) -> pathlib.Path:
    """Return ``<prefix>/lib/<package>/<executable>`` as ``ros2 run`` would find it.

    Raises
    ------
    FileNotFoundError
        When no prefix of ``AMENT_PREFIX_PATH`` has the package's marker or the executable.
    """
    env = os.environ if env is None else env
    prefixes = [p for p in env.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    for prefix in prefixes:
        marker = pathlib.Path(prefix, 'share', 'ament_index', 'resource_index', 'packages',
                              package)
        if marker.is_file():
            exe = pathlib.Path(prefix, 'lib', package, executable)
            if exe.is_file() and os.access(exe, os.X_OK):
                return exe
            raise FileNotFoundError(f'package {package!r} (prefix {prefix}) has no executable '
                                    f'{executable!r} in lib/{package}')
    raise FileNotFoundError(f'package {package!r} not found in AMENT_PREFIX_PATH={prefixes}')


def domain_id(value) -> int:
    """``value`` (an int or the text of ``ROS_DOMAIN_ID``) as a domain in [0, 101] (the
    range ROS 2 allows on Linux); ValueError otherwise."""
    try:
        domain = int(value)
    except (TypeError, ValueError):
        domain = None
    if domain is None or not 0 <= domain <= 101:
        raise ValueError(f'ROS_DOMAIN_ID must be an integer in [0, 101], got {value!r}')
    return domain


def ros_env(domain: int, log_dir: str | os.PathLike, base: dict | None = None) -> dict:
    """Environment for a node process: loopback DDS, its own domain and log directory."""
    domain = domain_id(domain)
    env = dict(os.environ if base is None else base)
    env.update(LOOPBACK_ENV)
    env['ROS_DOMAIN_ID'] = str(domain)
    env['ROS_LOG_DIR'] = str(log_dir)
    env['PYTHONUNBUFFERED'] = '1'
    return env


def ros_args(params_files=(), overrides: dict | None = None, remaps: dict | None = None,
             namespace: str | None = None, node_name: str | None = None,
             log_level: str | None = None) -> list[str]:
    """Build a ``--ros-args`` argument list (params files, ``-p`` overrides, remaps)."""
    args = ['--ros-args']
    for path in params_files:
        args += ['--params-file', str(path)]
    for key, value in (overrides or {}).items():
        if isinstance(value, bool):
            text = 'true' if value else 'false'
        elif isinstance(value, (list, tuple)):
            text = '[' + ','.join(repr(float(v)) if isinstance(v, float)
                                  else f"'{v}'" if isinstance(v, str) else str(v)
                                  for v in value) + ']'
        else:
            text = str(value)
        args += ['-p', f'{key}:={text}']
    if namespace:
        args += ['-r', f'__ns:={namespace}']
    if node_name:
        args += ['-r', f'__node:={node_name}']
    for src, dst in (remaps or {}).items():
        args += ['-r', f'{src}:={dst}']
    if log_level:
        args += ['--log-level', log_level]
    return args


class ForkedPopen:
    """What :class:`ProcessGroup` uses of :class:`subprocess.Popen` (``pid``, ``poll``,
    ``wait``, ``returncode``: negative for a signal), for a child made by ``os.fork``."""

    def __init__(self, pid: int, args: list) -> None:
        self.pid, self.args, self.returncode, self.stdin = pid, args, None, None

    def poll(self):
        if self.returncode is None:
            try:
                pid, status = os.waitpid(self.pid, os.WNOHANG)
            except ChildProcessError:   # reaped elsewhere: its code is lost
                self.returncode = 255
                return self.returncode
            if pid == self.pid:
                self.returncode = os.waitstatus_to_exitcode(status)
        return self.returncode

    def wait(self, timeout: float | None = None) -> int:
        deadline = None if timeout is None else time.monotonic() + timeout
        while self.poll() is None:
            if deadline is not None and time.monotonic() >= deadline:
                raise subprocess.TimeoutExpired(self.args, timeout)
            time.sleep(0.005)
        return self.returncode


def fork_allowed() -> bool:
    """Whether ``./fly`` forks its nodes (module doc): ``os.fork`` exists and
    ``PAYLOAD_FORK_NODES`` is not ``0``. Only a process that has never initialised rclpy
    may fork nodes: rclpy's signal handler and Fast DDS keep threads and singletons that a
    child would inherit without their threads (``./fly`` forks before its monitor's
    ``rclpy.init``; a test process that ran rclpy before must not)."""
    return hasattr(os, 'fork') and os.environ.get(FORK_ENV, '1') != '0'


# The compiled control laws the nodes load on first use (control.backend: compiled), which
# a forked node then inherits too (each a module that loads its ahead-of-time kernel).
PRELOAD_CORES = ('drone_agent.agent_compiled', 'payload_controller.control_compiled')


def preload_nodes() -> None:
    """Import every :data:`FORKABLE` module here and the message type support the nodes
    load when they create their endpoints (what the forked nodes share)."""
    import importlib
    for module in tuple(FORKABLE.values()) + PRELOAD_CORES:
        importlib.import_module(module)
    from payload_common.ros import standby
    standby.import_type_support()
    # rclpy's logger finds its caller with inspect.getframeinfo, whose first call maps every
    # loaded module to its real path (~700 realpath calls, 0.1-0.4 s of CPU): made once
    # here, the forked nodes inherit the map.
    import inspect
    inspect.getframeinfo(sys._getframe())
    # Everything loaded so far is permanent: the children's garbage collector then never
    # walks (nor writes to, unsharing the copy-on-write pages) what they inherited.
    import gc
    gc.freeze()


def _forked_child(module: str, argv: list, env: dict, log_fd: int, name: str) -> None:
    """In the child of ``os.fork``: become the node (never returns)."""
    code = 1
    try:
        os.setsid()
        null = os.open(os.devnull, os.O_RDONLY)
        os.dup2(null, 0)
        os.dup2(log_fd, 1)
        os.dup2(log_fd, 2)
        os.closerange(3, os.sysconf('SC_OPEN_MAX'))   # the parent's locks, pipes, logs
        sys.stdin = open(0, closefd=False)
        sys.stdout = open(1, 'w', buffering=1, closefd=False)
        sys.stderr = open(2, 'w', buffering=1, closefd=False)
        os.environ.clear()
        os.environ.update(env)
        for sig in (signal.SIGTERM, signal.SIGCHLD, signal.SIGPIPE):
            signal.signal(sig, signal.SIG_DFL)
        signal.signal(signal.SIGINT, signal.default_int_handler)
        _set_comm(name)
        import importlib
        sys.argv = list(argv)
        try:
            importlib.import_module(module).main(list(argv))
            code = 0
        except SystemExit as exc:
            code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
            if not isinstance(exc.code, (int, type(None))):
                print(exc.code, file=sys.stderr)
    except BaseException:   # noqa: BLE001 - a node's crash: its traceback to its log
        import traceback
        traceback.print_exc()
    finally:
        try:
            sys.stdout.flush()
            sys.stderr.flush()
        finally:
            os._exit(code)


def _set_comm(name: str) -> None:
    """The thread name the kernel shows (``ps -o comm``, ``top``) for a forked node."""
    try:
        import ctypes
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(15, name.encode()[:15], 0, 0, 0)   # PR_SET_NAME
    except (OSError, AttributeError):
        pass


@dataclass
class ManagedProcess:
    """One started process, its argv and its log file."""

    name: str
    argv: list
    popen: subprocess.Popen
    log_path: pathlib.Path

    @property
    def pid(self) -> int:
        return self.popen.pid

    def log_text(self) -> str:
        try:
            return self.log_path.read_text(errors='replace')
        except OSError:
            return ''


@dataclass
class ProcessGroup:
    """Processes started together and ended together (use as a context manager)."""

    env: dict
    log_dir: pathlib.Path
    procs: list = field(default_factory=list)
    # name -> ManagedProcess: warm standbys of nodes to respawn (payload_common.ros.standby)
    standbys: dict = field(default_factory=dict)
    # wrap(name, argv) -> argv: how a process is started (e.g. on a host of its own,
    # payload_bringup.netns); None starts argv as it is.
    wrap: object = None
    # name -> {variable: value}: what a process of that name gets on top of ``env`` (its
    # successors and standbys too), e.g. its PAYLOAD_SCHED_POLICY
    env_by_name: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.log_dir = pathlib.Path(self.log_dir)
        self.log_dir.mkdir(parents=True, exist_ok=True)

    def start(self, name: str, argv: list, env: dict | None = None) -> ManagedProcess:
        """Start ``argv`` in its own session; stdout and stderr go to ``<log_dir>/<name>.log``."""
        proc = self._spawn(name, argv, self.log_dir / f'{name}.log', env=env)
        self.procs.append(proc)
        return proc

    def _env_of(self, name: str, env: dict | None) -> dict:
        """``env`` if given, else the group's environment with ``name``'s own on top."""
        return env or {**self.env, **self.env_by_name.get(name, {})}

    def _spawn(self, name: str, argv: list, log_path: pathlib.Path, env: dict | None = None,
               stdin=subprocess.DEVNULL, run: list | None = None) -> ManagedProcess:
        """Popen ``run`` (default ``argv``), wrapped (``wrap``), in its own session, output to
        ``log_path``. The ManagedProcess keeps ``argv``, the command itself (a restart wraps
        it again)."""
        cmd = list(argv if run is None else run)
        cmd = self.wrap(name, cmd) if self.wrap is not None else cmd
        with open(log_path, 'wb') as log:
            env = self._env_of(name, env)
            popen = subprocess.Popen([str(a) for a in cmd], env=env, stdout=log,
                                     stderr=subprocess.STDOUT, stdin=stdin,
                                     start_new_session=True)
        return ManagedProcess(name, list(argv), popen, log_path)

    def start_node(self, name: str, package: str, executable: str, args: list,
                   env: dict | None = None, fork: bool = False) -> ManagedProcess:
        """Start ``ros2 run package executable args`` as ``name``; with ``fork`` (and a
        :data:`FORKABLE` node, no ``wrap``) as a fork of this process (module doc)."""
        exe = resolve_executable(package, executable, env or self.env)
        module = FORKABLE.get((package, executable))
        if not (fork and module and self.wrap is None):
            return self.start(name, [exe, *args], env)
        argv = [str(exe), *[str(a) for a in args]]
        log_path = self.log_dir / f'{name}.log'
        env = self._env_of(name, env)
        sys.stdout.flush()
        sys.stderr.flush()
        fd = os.open(log_path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        try:
            pid = os.fork()
        except OSError:
            os.close(fd)
            raise
        if pid == 0:
            _forked_child(module, argv, env, fd, name)   # never returns
        os.close(fd)
        proc = ManagedProcess(name, [exe, *args], ForkedPopen(pid, argv), log_path)
        self.procs.append(proc)
        return proc

    def get(self, name: str) -> ManagedProcess:
        """The (current) process named ``name``; KeyError if none."""
        for proc in self.procs:
            if proc.name == name:
                return proc
        raise KeyError(f'no process named {name!r}')

    def _next_log(self, name: str) -> pathlib.Path:
        n = sum(1 for p in self.log_dir.glob(f'{name}.*.log')) + 1
        return self.log_dir / f'{name}.{n}.log'

    def start_standby(self, proc: ManagedProcess) -> ManagedProcess:
        """Start a warm standby of ``proc`` (payload_common.ros.standby: its entry point
        imported, waiting for ``go`` on stdin) that :meth:`respawn` turns into ``proc``'s
        successor. Its log is the successor's, ``<name>.<n>.log``."""
        if proc.name in self.standbys:
            return self.standbys[proc.name]
        standby = self._spawn(proc.name, proc.argv, self._next_log(proc.name),
                              stdin=subprocess.PIPE,
                              run=[sys.executable, '-m', 'payload_common.ros.standby',
                                   *proc.argv])
        self.standbys[proc.name] = standby
        return standby

    def respawn(self, proc: ManagedProcess) -> ManagedProcess:
        """Start ``proc``'s argv again under the same name (it must have exited): its warm
        standby if it has a live one (told ``go``), else a new process. Its log goes to
        ``<name>.<n>.log`` (n = 1, 2, ...) and it replaces ``proc`` in the group."""
        if proc.popen.poll() is None:
            raise RuntimeError(f'{proc.name} is still running')
        standby = self.standbys.pop(proc.name, None)
        new = None
        if standby is not None and standby.popen.poll() is None:
            try:
                standby.popen.stdin.write(b'go\n')   # payload_common.ros.standby.GO
                standby.popen.stdin.close()
                new = standby
            except OSError:   # it died meanwhile: start a new process below
                new = None
        if new is None:
            if standby is not None:
                self._end_standby(standby)
            new = self._spawn(proc.name, proc.argv, self._next_log(proc.name))
        self.procs[self.procs.index(proc)] = new
        return new

    def _end_standby(self, standby: ManagedProcess) -> int:
        """A standby not needed any more: end of stdin (it exits 0), then by its PID."""
        try:
            standby.popen.stdin.close()
        except OSError:
            pass
        try:
            return standby.popen.wait(2.0)
        except subprocess.TimeoutExpired:
            return self.stop(standby, 0.5)

    def cpu_seconds(self) -> dict:
        """User + system CPU time [s] of each running process (from /proc)."""
        out = {}
        tick = os.sysconf('SC_CLK_TCK')
        for proc in self.procs:
            try:
                fields = pathlib.Path(f'/proc/{proc.pid}/stat').read_text().rsplit(')', 1)[1]
                vals = fields.split()
                out[proc.name] = (int(vals[11]) + int(vals[12])) / tick
            except (OSError, IndexError, ValueError):
                out[proc.name] = None
        return out

    def failed(self) -> list:
        """Processes that have exited with a non-zero code."""
        return [p for p in self.procs if p.popen.poll() not in (None, 0)]

    def stop(self, proc: ManagedProcess, timeout_s: float = 5.0) -> int:
        """End one process by its PID: SIGINT, then SIGTERM, then SIGKILL. Return its code."""
        for sig, wait_s in ((signal.SIGINT, timeout_s), (signal.SIGTERM, 2.0),
                            (signal.SIGKILL, 2.0)):
            if proc.popen.poll() is not None:
                break
            try:
                os.kill(proc.pid, sig)
            except ProcessLookupError:
                break
            try:
                proc.popen.wait(wait_s)
            except subprocess.TimeoutExpired:
                continue
        # Reap anything the process left in its own session.
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except (ProcessLookupError, PermissionError):
            pass
        return proc.popen.wait()

    def stop_all(self, timeout_s: float = 5.0, last: tuple = (), last_timeout_s: float = 30.0
                 ) -> dict:
        """End every process (SIGINT to all first, so they shut down in parallel).

        Processes named in ``last`` (e.g. a recorder that must close its bag) are stopped
        after all the others, with their own, longer timeout.
        """
        for standby in list(self.standbys.values()):
            self._end_standby(standby)
        self.standbys.clear()
        first = [p for p in self.procs if p.name not in last]
        later = [p for p in self.procs if p.name in last]
        codes = self._stop_group(first, timeout_s)
        codes.update(self._stop_group(later, last_timeout_s))
        return {p.name: codes[p.name] for p in self.procs}

    def _stop_group(self, procs: list, timeout_s: float) -> dict:
        for proc in procs:
            if proc.popen.poll() is None:
                try:
                    os.kill(proc.pid, signal.SIGINT)
                except ProcessLookupError:
                    pass
        deadline = time.monotonic() + timeout_s
        for proc in procs:
            try:
                proc.popen.wait(max(0.0, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                pass
        return {proc.name: self.stop(proc, 0.5) for proc in procs}

    def __enter__(self) -> 'ProcessGroup':
        return self

    def __exit__(self, *exc) -> None:
        self.stop_all()
