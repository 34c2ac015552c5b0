//! Who can reach the rig: the files of one iceoryx2 universe (its shared-memory segments in `/dev/shm`, its
//! other files under the root directory) belong to the user who runs the rig, or to the operators' group
//! (`--ipc-group`), and nobody else can write any of them.
//!
//! - **Names nobody else can take.** The prefix of every segment carries the owner and a secret:
//!   `rbrps.u<uid>.<secret>.` for a user's rig, `rbrps.g<gid>.<secret>.` for a group's, followed by
//!   `--ipc-prefix` if given. The secret (16 random hex digits) is made once per root and kept in it
//!   ([`SECRET_FILE`], readable only through the private root), so another user can neither meet our
//!   segments by accident (their rbrps uses their own uid and root) nor create one of their names in
//!   advance in the shared `/dev/shm`.
//! - **A private root.** The default root is `/run/rbrps` for root and `/tmp/rbrps-<uid>` for other users
//!   (`/tmp/rbrps-g<gid>` for a group), created mode 0700 (02770 with the group) and checked at every start:
//!   a root that is a link, is not ours (or the group's), or that others can write is refused, naming its
//!   path, owner and mode.
//! - **Segments checked at every start.** Every segment of the prefix must be ours (or the group's), not
//!   writable by others, and not broken: iceoryx2 0.10.0 waits forever on a segment that was truncated to
//!   0 bytes, and fails without a name on a garbled global management segment. Both are refused here first,
//!   naming the file and what to do. A group member's segment that iceoryx2 has just made with the
//!   member's own group is waited for, briefly ([`HANDOVER`]), until the member gives it to the group.
//! - **Modes corrected.** iceoryx2 0.10.0 makes its global management segment world-writable on purpose
//!   (`enable_global_access(true)` in `iceoryx2::node::global_management_segment`). rbrps creates that
//!   segment itself before iceoryx2 would, with the owner's mode, and after opening its ports corrects
//!   every file it owns to 0600 (0660 with the group; directories 0700 / 02770).
//!
//! Knows the file system, the process's ids and iceoryx2's file layout; nothing of the rig.

use super::IpcError;
use std::os::unix::fs::{MetadataExt, PermissionsExt};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// Where POSIX shared memory lives on Linux.
pub const SHM_DIR: &str = "/dev/shm";

/// The file in the root that holds the universe's secret (the part of the prefix nobody else knows).
pub const SECRET_FILE: &str = "rbrps.secret";

/// The file name of iceoryx2 0.10.0's global management segment after the prefix: the SHA-1 of its
/// storage type's name (`iceoryx2::node::global_management_segment::State`), then the node suffix and the
/// version. A test pins it against the file iceoryx2 really creates.
pub const GLOBAL_MGMT_NAME: &str = "9204dd183d1c4d8e1ff592a30766ffa6765aa8b5_node.0_10_0.global_mgmt";

/// The global management segment's size and its first 8 bytes: iceoryx2's `Data<State>` is the package
/// version `(major << 32) | (minor << 16) | patch` as a little-endian u64, then the u32 node counter, padded.
const GLOBAL_MGMT_SIZE: u64 = 16;
const GLOBAL_MGMT_VERSION: u64 = 10 << 16;

/// The operators' group of a rig (`--ipc-group`): its members may command the rig, nobody else.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct OperatorGroup {
    /// The group id.
    pub gid: u32,
    /// Its name (or the number, for a group the system does not name).
    pub name: String,
}

impl OperatorGroup {
    /// The group named `text` (a name from the group database, or a number).
    pub fn parse(text: &str) -> Result<Self, IpcError> {
        if let Ok(gid) = text.parse::<u32>() {
            return Ok(Self { gid, name: group_name(gid).unwrap_or_else(|| gid.to_string()) });
        }
        group_id(text).map(|gid| Self { gid, name: text.to_string() }).ok_or_else(|| IpcError::Setting {
            what: "operators' group",
            value: text.to_string(),
            message: "no such group (getent group lists them; a number is taken as a group id)".into(),
        })
    }

    /// Whether this process is a member (its effective or a supplementary group), or root.
    pub fn has_me(&self) -> bool {
        // Root reaches every file whatever its group: refusing it would protect nothing.
        // SAFETY: getegid has no preconditions.
        if euid() == 0 || unsafe { libc::getegid() } == self.gid {
            return true;
        }
        let mut groups = vec![0 as libc::gid_t; 256];
        // SAFETY: the buffer holds `groups.len()` entries.
        let n = unsafe { libc::getgroups(groups.len() as libc::c_int, groups.as_mut_ptr()) };
        n > 0 && groups[..n as usize].contains(&self.gid)
    }
}

/// The effective user id of this process.
pub fn euid() -> u32 {
    // SAFETY: geteuid has no preconditions.
    unsafe { libc::geteuid() }
}

/// `name (uid N)`, or `uid N` for a user the system does not name.
pub fn describe_user(uid: u32) -> String {
    user_name(uid).map_or(format!("uid {uid}"), |n| format!("{n} (uid {uid})"))
}

/// `name (gid N)`, or `gid N`.
pub fn describe_group(gid: u32) -> String {
    group_name(gid).map_or(format!("gid {gid}"), |n| format!("{n} (gid {gid})"))
}

fn user_name(uid: u32) -> Option<String> {
    let mut buf = vec![0 as libc::c_char; 4096];
    // SAFETY: zeroed passwd, a buffer of the given length, and an out pointer; getpwuid_r writes within them.
    unsafe {
        let mut pw: libc::passwd = std::mem::zeroed();
        let mut out = std::ptr::null_mut();
        libc::getpwuid_r(uid, &mut pw, buf.as_mut_ptr(), buf.len(), &mut out);
        (!out.is_null()).then(|| std::ffi::CStr::from_ptr(pw.pw_name).to_string_lossy().into_owned())
    }
}

fn group_name(gid: u32) -> Option<String> {
    let mut buf = vec![0 as libc::c_char; 16384];
    // SAFETY: as in `user_name`, for getgrgid_r.
    unsafe {
        let mut gr: libc::group = std::mem::zeroed();
        let mut out = std::ptr::null_mut();
        libc::getgrgid_r(gid, &mut gr, buf.as_mut_ptr(), buf.len(), &mut out);
        (!out.is_null()).then(|| std::ffi::CStr::from_ptr(gr.gr_name).to_string_lossy().into_owned())
    }
}

fn group_id(name: &str) -> Option<u32> {
    let name = std::ffi::CString::new(name).ok()?;
    let mut buf = vec![0 as libc::c_char; 16384];
    // SAFETY: as in `user_name`, for getgrnam_r with a NUL-terminated name.
    unsafe {
        let mut gr: libc::group = std::mem::zeroed();
        let mut out = std::ptr::null_mut();
        libc::getgrnam_r(name.as_ptr(), &mut gr, buf.as_mut_ptr(), buf.len(), &mut out);
        (!out.is_null()).then_some(gr.gr_gid)
    }
}

/// Who owns a universe, and so who may reach it: one user, or the operators' group.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Owner {
    /// The user running this process.
    User(u32),
    /// The operators' group.
    Group(OperatorGroup),
}

impl Owner {
    /// This process's user, or `group`.
    pub fn of(group: Option<&OperatorGroup>) -> Self {
        group.map_or(Self::User(euid()), |g| Self::Group(g.clone()))
    }

    /// `u<uid>` or `g<gid>`: the part of the prefix and root names that says whose they are.
    pub fn tag(&self) -> String {
        match self {
            Self::User(uid) => format!("u{uid}"),
            Self::Group(g) => format!("g{}", g.gid),
        }
    }

    /// The default root: `/run/rbrps` for root, else `/tmp/rbrps-<uid>`; `/tmp/rbrps-g<gid>` for a group.
    pub fn default_root(&self) -> PathBuf {
        match self {
            Self::User(0) if run_is_roots() => PathBuf::from("/run/rbrps"),
            Self::User(uid) => PathBuf::from(format!("/tmp/rbrps-{uid}")),
            Self::Group(g) => PathBuf::from(format!("/tmp/rbrps-g{}", g.gid)),
        }
    }

    /// The mode a file of ours gets: owner-only, or owner and group (read and write as the owner has them).
    fn file_mode(&self, mode: u32, dir: bool) -> u32 {
        let own = mode & 0o700;
        match self {
            Self::User(_) => own,
            Self::Group(_) if dir => own | 0o070 | 0o2000,
            Self::Group(_) => own | ((own >> 3) & 0o060),
        }
    }

    /// Whether a file with this owner and group belongs to the universe.
    fn accepts(&self, uid: u32, gid: u32) -> bool {
        match self {
            Self::User(me) => uid == *me,
            Self::Group(g) => uid == euid() || gid == g.gid,
        }
    }

    fn who(&self) -> String {
        match self {
            Self::User(uid) => format!("you ({})", describe_user(*uid)),
            Self::Group(g) => format!("you or the operators' group {}", describe_group(g.gid)),
        }
    }
}

/// `/run` exists, is root's and only root can write it (not so in some containers).
fn run_is_roots() -> bool {
    std::fs::symlink_metadata("/run").is_ok_and(|m| m.is_dir() && m.uid() == 0 && m.mode() & 0o022 == 0)
}

fn io_error(path: &Path, action: &'static str, e: std::io::Error) -> IpcError {
    IpcError::Io { path: path.to_path_buf(), action, message: e.to_string() }
}

/// Creates the root if it is missing (mode 0700, or 02770 and the group), then checks it: a directory, not
/// a link, the owner's (or the group's), and writable by nobody else.
pub fn prepare_root(root: &Path, owner: &Owner) -> Result<(), IpcError> {
    if let Owner::Group(g) = owner
        && !g.has_me()
    {
        return Err(IpcError::NotInGroup { group: g.name.clone(), gid: g.gid, user: describe_user(euid()) });
    }
    if std::fs::symlink_metadata(root).is_err() {
        create_root(root, owner)?;
    }
    check_root(root, owner)
}

fn create_root(root: &Path, owner: &Owner) -> Result<(), IpcError> {
    if let Some(parent) = root.parent() {
        std::fs::create_dir_all(parent)
            .map_err(|e| io_error(parent, "create the parent of the ipc root", e))?;
    }
    match std::fs::create_dir(root) {
        Ok(()) => {}
        // Made by someone else just now: the check that follows judges it.
        Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => return Ok(()),
        Err(e) => return Err(io_error(root, "create the ipc root", e)),
    }
    if let Owner::Group(g) = owner {
        std::os::unix::fs::chown(root, None, Some(g.gid))
            .map_err(|e| io_error(root, "give the ipc root to the group", e))?;
    }
    let mode = owner.file_mode(0o700, true);
    std::fs::set_permissions(root, std::fs::Permissions::from_mode(mode))
        .map_err(|e| io_error(root, "set the mode of the ipc root", e))
}

/// Refuses a root that another user could change under the rig.
pub fn check_root(root: &Path, owner: &Owner) -> Result<(), IpcError> {
    let meta = std::fs::symlink_metadata(root).map_err(|e| io_error(root, "inspect the ipc root", e))?;
    let (uid, gid, mode) = (meta.uid(), meta.gid(), meta.mode() & 0o7777);
    let problem = if meta.file_type().is_symlink() {
        Some("is a symbolic link (give the directory itself)")
    } else if !meta.is_dir() {
        Some("is not a directory")
    } else if !owner.accepts(uid, gid) {
        Some("belongs to someone else")
    } else if mode & 0o002 != 0 || (matches!(owner, Owner::User(_)) && mode & 0o020 != 0) {
        Some("can be written by other users")
    } else {
        None
    };
    match problem {
        None => Ok(()),
        Some(problem) => Err(IpcError::UnsafeRoot {
            path: root.to_path_buf(),
            problem,
            owner: describe_user(uid),
            group: describe_group(gid),
            mode,
            allowed: owner.who(),
        }),
    }
}

/// What is wrong with one segment of the universe.
fn segment_problem(path: &Path, owner: &Owner) -> Result<Option<SegmentProblem>, IpcError> {
    let meta = match std::fs::symlink_metadata(path) {
        Ok(m) => m,
        // Gone since the listing (a process ended): nothing to judge.
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(io_error(path, "inspect a segment", e)),
    };
    let (uid, gid, mode) = (meta.uid(), meta.gid(), meta.mode() & 0o7777);
    if !meta.file_type().is_file() {
        return Ok(Some(SegmentProblem::NotAFile));
    }
    if !owner.accepts(uid, gid) {
        return Ok(Some(SegmentProblem::Foreign { owner: describe_user(uid), mode }));
    }
    if mode & 0o002 != 0 && uid != euid() {
        return Ok(Some(SegmentProblem::Open { owner: describe_user(uid), mode }));
    }
    // A segment iceoryx2 is creating has no read permission yet (it sets its final mode once it is sized
    // and initialised); a readable one of 0 bytes is broken.
    if mode & 0o400 != 0 && meta.len() == 0 {
        return Ok(Some(SegmentProblem::Truncated { size: 0, expected: None }));
    }
    if path.to_string_lossy().ends_with(GLOBAL_MGMT_NAME) {
        return global_mgmt_problem(path, meta.len());
    }
    Ok(None)
}

fn global_mgmt_problem(path: &Path, size: u64) -> Result<Option<SegmentProblem>, IpcError> {
    if size != GLOBAL_MGMT_SIZE {
        return Ok(Some(SegmentProblem::Truncated { size, expected: Some(GLOBAL_MGMT_SIZE) }));
    }
    let bytes = std::fs::read(path).map_err(|e| io_error(path, "read the global management segment", e))?;
    let version = u64::from_le_bytes(bytes[..8].try_into().expect("16 bytes read"));
    Ok((bytes.len() as u64 == GLOBAL_MGMT_SIZE && version != GLOBAL_MGMT_VERSION).then_some(
        SegmentProblem::Garbage {
            found: format!("{version:#x}"),
            expected: format!("{GLOBAL_MGMT_VERSION:#x}"),
        },
    ))
}

/// What can be wrong with a segment.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum SegmentProblem {
    /// Not a regular file (a link, a directory, a device).
    NotAFile,
    /// Another user's file under our prefix.
    Foreign {
        /// Its owner.
        owner: String,
        /// Its mode.
        mode: u32,
    },
    /// A file of the group's that others can write.
    Open {
        /// Its owner.
        owner: String,
        /// Its mode.
        mode: u32,
    },
    /// Shorter than it must be (iceoryx2 would wait for it forever).
    Truncated {
        /// Its size, bytes.
        size: u64,
        /// The size it must have, where it is known.
        expected: Option<u64>,
    },
    /// Its contents are not what iceoryx2 0.10.0 writes.
    Garbage {
        /// The version word found.
        found: String,
        /// The one iceoryx2 0.10.0 writes.
        expected: String,
    },
}

impl std::fmt::Display for SegmentProblem {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::NotAFile => write!(f, "is not a regular file"),
            Self::Foreign { owner, mode } => {
                write!(f, "belongs to {owner} (mode {mode:04o}), not to the rig's operators")
            }
            Self::Open { owner, mode } => {
                write!(f, "belongs to {owner} and others can write it (mode {mode:04o})")
            }
            Self::Truncated { size, expected: Some(e) } => {
                write!(f, "is truncated or broken ({size} bytes, {e} expected)")
            }
            Self::Truncated { size, expected: None } => write!(f, "is truncated ({size} bytes)"),
            Self::Garbage { found, expected } => {
                write!(f, "holds garbage (version word {found}, iceoryx2 0.10.0 writes {expected})")
            }
        }
    }
}

/// Every segment of the universe whose names start with `prefix`.
pub fn segments(prefix: &str) -> Result<Vec<PathBuf>, IpcError> {
    let dir = Path::new(SHM_DIR);
    let entries = std::fs::read_dir(dir).map_err(|e| io_error(dir, "list the shared memory", e))?;
    Ok(entries
        .filter_map(|e| e.ok()?.file_name().into_string().ok())
        .filter(|n| n.starts_with(prefix))
        .map(|n| dir.join(n))
        .collect())
}

/// How long a segment another member of the group has just made may stay outside the group. iceoryx2
/// creates a segment with its creator's own group; the member gives it to the operators' group once its
/// ports are open, milliseconds later. A controller starting in between must wait for that, not refuse
/// the member's file as another user's.
pub const HANDOVER: Duration = Duration::from_secs(2);

/// Checks every segment of the universe before iceoryx2 opens any (see the module docs); a segment of
/// ours with too open a mode (the global management segment iceoryx2 made 0666) is corrected first. A
/// group member's segment younger than [`HANDOVER`] is waited for (at most [`HANDOVER`] in all).
pub fn check_segments(prefix: &str, owner: &Owner) -> Result<(), IpcError> {
    let deadline = Instant::now() + HANDOVER;
    loop {
        match first_problem(prefix, owner)? {
            None => return Ok(()),
            Some((path, problem)) if Instant::now() < deadline && in_handover(&path, &problem, owner) => {
                std::thread::sleep(Duration::from_millis(10));
            }
            Some((path, problem)) => return Err(IpcError::Segment { path, problem }),
        }
    }
}

fn first_problem(prefix: &str, owner: &Owner) -> Result<Option<(PathBuf, SegmentProblem)>, IpcError> {
    let me = euid();
    for path in segments(prefix)? {
        if let Ok(meta) = std::fs::symlink_metadata(&path)
            && meta.uid() == me
            && meta.file_type().is_file()
        {
            set_mode(&path, &meta, owner)?;
        }
        if let Some(problem) = segment_problem(&path, owner)? {
            return Ok(Some((path, problem)));
        }
    }
    Ok(None)
}

/// Whether `problem` may be a group member's fresh segment not yet given to the group: only in a group's
/// universe (nobody outside the group knows its prefix), and only for a file changed less than
/// [`HANDOVER`] ago (giving it to the group changes it again, so a file that stays foreign ages out). A
/// member's segment that is gone meanwhile (the member ended) is no problem either: look again.
fn in_handover(path: &Path, problem: &SegmentProblem, owner: &Owner) -> bool {
    if !matches!((owner, problem), (Owner::Group(_), SegmentProblem::Foreign { .. })) {
        return false;
    }
    match std::fs::symlink_metadata(path) {
        Ok(m) => {
            let nanos = Duration::new(m.ctime().max(0) as u64, m.ctime_nsec().clamp(0, 999_999_999) as u32);
            (std::time::UNIX_EPOCH + nanos).elapsed().is_ok_and(|age| age < HANDOVER)
        }
        Err(e) => e.kind() == std::io::ErrorKind::NotFound,
    }
}

/// The universe's secret: read from [`SECRET_FILE`] in the (checked) root, or made and written there the
/// first time. Refuses a file that is not the owner's, or not 16 hex digits.
///
/// The file appears whole or not at all: the secret is written to a file of this process's own first,
/// then hard-linked to its name, which fails if another process was first (the controller and an
/// operator's console may start together). A reader never meets a secret half written, so there is
/// nothing to wait for.
pub fn secret(root: &Path, owner: &Owner) -> Result<String, IpcError> {
    let path = root.join(SECRET_FILE);
    if !path.exists() {
        let fresh = format!("{:016x}", random_u64(&path)?);
        let draft = root.join(format!(".{SECRET_FILE}.{}.{fresh}", std::process::id()));
        let linked = write_draft(&draft, &fresh, owner).and_then(|()| {
            std::fs::hard_link(&draft, &path).map_err(|e| io_error(&path, "create the secret", e))
        });
        let _ = std::fs::remove_file(&draft);
        match linked {
            Ok(()) => return Ok(fresh),
            Err(IpcError::Io { .. }) if path.exists() => {}
            Err(e) => return Err(e),
        }
    }
    read_secret(&path, owner)
}

/// Writes `secret` to the new file `draft`, with the owner's mode.
fn write_draft(draft: &Path, secret: &str, owner: &Owner) -> Result<(), IpcError> {
    use std::io::Write;
    use std::os::unix::fs::OpenOptionsExt;
    let mut file = std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .mode(0o600)
        .custom_flags(libc::O_NOFOLLOW)
        .open(draft)
        .map_err(|e| io_error(draft, "create the secret", e))?;
    let meta = file.metadata().map_err(|e| io_error(draft, "inspect the secret", e))?;
    set_mode(draft, &meta, owner)?;
    file.write_all(secret.as_bytes()).map_err(|e| io_error(draft, "write the secret", e))
}

fn read_secret(path: &Path, owner: &Owner) -> Result<String, IpcError> {
    if let Some(problem) = segment_problem(path, owner)? {
        return Err(IpcError::Segment { path: path.to_path_buf(), problem });
    }
    let text = std::fs::read_to_string(path).map_err(|e| io_error(path, "read the secret", e))?;
    if text.len() == 16 && text.bytes().all(|b| b.is_ascii_hexdigit()) {
        return Ok(text);
    }
    Err(IpcError::Segment {
        path: path.to_path_buf(),
        problem: SegmentProblem::Garbage {
            found: "not 16 hex digits".into(),
            expected: "16 hex digits".into(),
        },
    })
}

fn random_u64(path: &Path) -> Result<u64, IpcError> {
    let mut bytes = [0u8; 8];
    // SAFETY: getrandom writes at most `bytes.len()` bytes into the buffer.
    let n = unsafe { libc::getrandom(bytes.as_mut_ptr().cast(), bytes.len(), 0) };
    if n != bytes.len() as isize {
        return Err(io_error(path, "draw the secret", std::io::Error::last_os_error()));
    }
    Ok(u64::from_ne_bytes(bytes))
}

/// Creates the universe's global management segment with the owner's mode if it does not exist yet, the way
/// iceoryx2 0.10.0 would initialise it (version word, node counter 0), so that it is never world-writable.
pub fn create_global_mgmt(prefix: &str, owner: &Owner) -> Result<(), IpcError> {
    use std::io::Write;
    use std::os::unix::fs::OpenOptionsExt;
    let path = Path::new(SHM_DIR).join(format!("{prefix}{GLOBAL_MGMT_NAME}"));
    let mut file = match std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .mode(0o600)
        .custom_flags(libc::O_NOFOLLOW)
        .open(&path)
    {
        Ok(f) => f,
        Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => return Ok(()),
        Err(e) => return Err(io_error(&path, "create the global management segment", e)),
    };
    let mut bytes = [0u8; GLOBAL_MGMT_SIZE as usize];
    bytes[..8].copy_from_slice(&GLOBAL_MGMT_VERSION.to_le_bytes());
    file.write_all(&bytes).map_err(|e| io_error(&path, "write the global management segment", e))?;
    set_mode(&path, &file.metadata().map_err(|e| io_error(&path, "inspect a segment", e))?, owner)
}

fn set_mode(path: &Path, meta: &std::fs::Metadata, owner: &Owner) -> Result<(), IpcError> {
    if let Owner::Group(g) = owner
        && meta.gid() != g.gid
    {
        std::os::unix::fs::chown(path, None, Some(g.gid))
            .map_err(|e| io_error(path, "give a file to the group", e))?;
    }
    let mode = meta.mode() & 0o7777;
    let wanted = owner.file_mode(mode, meta.is_dir());
    if mode != wanted {
        std::fs::set_permissions(path, std::fs::Permissions::from_mode(wanted))
            .map_err(|e| io_error(path, "correct the mode of a file", e))?;
    }
    Ok(())
}

/// Corrects the mode (and group) of every file of the universe this process owns: its segments in
/// `/dev/shm` and everything under the root. Files that vanish meanwhile are skipped.
pub fn correct_modes(prefix: &str, root: &Path, owner: &Owner) -> Result<(), IpcError> {
    let mut paths = segments(prefix)?;
    collect(root, &mut paths);
    let me = euid();
    for path in paths {
        match std::fs::symlink_metadata(&path) {
            Ok(meta) if meta.uid() == me && !meta.file_type().is_symlink() => set_mode(&path, &meta, owner)?,
            _ => {}
        }
    }
    Ok(())
}

fn collect(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).into_iter().flatten().flatten() {
        let path = entry.path();
        if entry.file_type().is_ok_and(|t| t.is_dir()) {
            collect(&path, out);
        }
        out.push(path);
    }
}
