//! The reads and writes of a communication step, planned once from the connections: one get
//! call per source instance and type for every value it gives while its state stays the same,
//! one set call per destination instance and type. The same values as link by link: an
//! instance's outputs are a function of its state and its inputs, which change only where it is
//! set or steps, so that every output read between two such changes is read once, when it is
//! first needed; and the inputs it takes between two steps are those of one instant, in no order.

use super::{Link, Port, read, write};
use crate::ssp::System;
use crate::{Binding, Error, Slave};
use fmi_model_description::ValueType;
use std::collections::HashMap;
use std::ops::Range;

/// How a group of values is read.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
enum Group {
    /// `fmi2GetReal` (`fmi3GetFloat64`).
    Real,
    /// `fmi2GetInteger` (`fmi3GetInt32`): Integers, and FMI 2.0's Enumerations.
    Integer,
    /// `fmi2GetBoolean`.
    Boolean,
}

impl Group {
    /// The group that reads a source of `kind` on `slave`, if one does (the others, FMI 3.0's
    /// sized integers, Float32 and Enumerations, are read one by one as before).
    fn of(kind: ValueType, slave: &Slave) -> Option<Group> {
        let fmi2 = matches!(slave.fmu().api, Binding::Fmi2(_));
        match kind {
            ValueType::Float64 => Some(Group::Real),
            ValueType::Int32 => Some(Group::Integer),
            ValueType::Enumeration if fmi2 => Some(Group::Integer),
            ValueType::Boolean => Some(Group::Boolean),
            _ => None,
        }
    }
}

/// One get call: values of one type of one instance, written to `Reads::values` from `at` on.
struct Fetch {
    slave: usize,
    group: Group,
    vrs: Vec<u32>,
    at: usize,
    /// The Integers' and FMI 2.0's Booleans' values as their call gives them; FMI 3.0's
    /// Booleans' (C bools, a byte each).
    ints: Vec<i32>,
    bytes: Vec<u8>,
    /// Whether some of its values are taken in the next step, before the instance changes
    /// ([`Reads::carry_over`]), and its instance's [`Slave::input_changes`] when it last read
    /// (`None`: not yet).
    carry: bool,
    read_at: Option<u64>,
}

impl Fetch {
    /// Makes the call; its values go to `values` as [`Slave::get_number`] gives them.
    #[inline(always)]
    fn run(&mut self, slaves: &mut [Slave], values: &mut [f64]) -> Result<(), Error> {
        let (Some(s), Some(out)) = (slaves.get_mut(self.slave), values.get_mut(self.at..self.at + self.vrs.len())) else { return Err(unplanned()) };
        if self.carry {
            self.read_at = Some(s.input_changes());
        }
        match self.group {
            Group::Real => return s.get_real(&self.vrs, out),
            Group::Integer => s.get_discrete(false, &self.vrs, &mut self.ints)?,
            Group::Boolean if !self.bytes.is_empty() => {
                s.get_bool_bytes(&self.vrs, &mut self.bytes)?;
                for (x, &b) in out.iter_mut().zip(&self.bytes) {
                    *x = f64::from(u8::from(b != 0));
                }
                return Ok(());
            }
            Group::Boolean => s.get_discrete(true, &self.vrs, &mut self.ints)?,
        }
        for (x, &i) in out.iter_mut().zip(&self.ints) {
            *x = f64::from(i);
        }
        Ok(())
    }
}

/// A plan whose indices do not fit the run's instances or values: this master's own mistake.
#[cold]
#[inline(never)]
fn unplanned() -> Error {
    Error::Usage { instance: String::new(), message: "internal error: a planned exchange does not fit the system".into() }
}

/// The source values of the links (or of any ports: the recorded ones), read in as few calls
/// as the order of the step allows.
pub(super) struct Reads {
    fetches: Vec<Fetch>,
    /// For each position in the step's sequence: the fetches made there.
    at: Vec<Range<usize>>,
    /// Every value fetched, as a number, at the places the fetches write them.
    values: Vec<f64>,
    /// For each source: its value's place in `values`, or `None`: read on its own.
    slot: Vec<Option<usize>>,
    /// For each source: the fetch that reads it.
    fetch_of: Vec<Option<usize>>,
    /// The fetches whose values serve the next step too ([`Fetch::carry`]).
    carried: Vec<usize>,
}

impl Reads {
    /// The reads of a step that visits `sequence` in turn: at each position, the sources read
    /// there (indices into `sources`) and the instance that is set and may step after them (its
    /// state changes there: a later read of it is a new call). Sources marked `false` in
    /// `planned` are read on their own.
    ///
    /// The sequence repeats, step after step: a source read before its instance changes in a
    /// step is read in the same state as after its last change in the step before (nothing
    /// steps it or is set into it in between), so that where the step reads that instance and
    /// type after its last change too, that call reads it for the next step as well
    /// ([`Reads::carry_over`]).
    pub(super) fn new(sources: &[Port], slaves: &[Slave], sequence: &[(Vec<usize>, Option<usize>)], planned: &[bool]) -> Reads {
        let group = |k: usize| Group::of(sources[k].kind, &slaves[sources[k].slave]).filter(|_| planned.get(k) == Some(&true));
        // each instance's version at the end of the step, and the instances and types read then
        let mut last = vec![0u64; slaves.len()];
        let mut read_last = std::collections::HashSet::new();
        for (consumed, changed) in sequence.iter().rev() {
            // (a position's reads come before its change)
            if let Some(i) = changed {
                last[*i] += 1;
            }
            for &k in consumed {
                let i = sources[k].slave;
                if let Some(g) = group(k).filter(|_| last[i] == 0) {
                    read_last.insert((i, g));
                }
            }
        }
        let mut version = vec![0u64; slaves.len()];
        let mut open: HashMap<(usize, u64, Group), usize> = HashMap::new();
        let mut fetches: Vec<Fetch> = Vec::new();
        let mut at = Vec::with_capacity(sequence.len());
        let mut source = vec![None; sources.len()];
        let mut carried = Vec::new();
        let take = |fetches: &mut Vec<Fetch>, f: usize, vr: u32| {
            let vrs = &mut fetches[f].vrs;
            vrs.iter().position(|&v| v == vr).unwrap_or_else(|| {
                vrs.push(vr);
                vrs.len() - 1
            })
        };
        for (consumed, changed) in sequence {
            let start = fetches.len();
            for &k in consumed {
                let from = sources[k];
                let Some(g) = group(k) else { continue };
                let v = version[from.slave];
                if v == 0 && last[from.slave] > 0 && read_last.contains(&(from.slave, g)) {
                    carried.push((k, g));
                    continue;
                }
                let f = *open.entry((from.slave, v, g)).or_insert_with(|| {
                    fetches.push(Fetch { slave: from.slave, group: g, vrs: Vec::new(), at: 0, ints: Vec::new(), bytes: Vec::new(), carry: false, read_at: None });
                    fetches.len() - 1
                });
                source[k] = Some((f, take(&mut fetches, f, from.vr)));
            }
            at.push(start..fetches.len());
            if let Some(i) = changed {
                version[*i] += 1;
            }
        }
        for (k, g) in carried {
            let from = sources[k];
            let Some(&f) = open.get(&(from.slave, last[from.slave], g)) else { continue };
            fetches[f].carry = true;
            source[k] = Some((f, take(&mut fetches, f, from.vr)));
        }
        let mut n = 0;
        for f in &mut fetches {
            f.at = n;
            n += f.vrs.len();
            let fmi3 = slaves.get(f.slave).is_some_and(|s| matches!(s.fmu().api, Binding::Fmi3(_)));
            match f.group {
                Group::Real => {}
                Group::Boolean if fmi3 => f.bytes = vec![0; f.vrs.len()],
                Group::Integer | Group::Boolean => f.ints = vec![0; f.vrs.len()],
            }
        }
        let slot = source.iter().map(|s| s.and_then(|(f, j): (usize, usize)| Some(fetches.get(f)?.at + j))).collect();
        let fetch_of = source.iter().map(|s| s.map(|(f, _)| f)).collect();
        let carried = fetches.iter().enumerate().filter(|(_, f)| f.carry).map(|(k, _)| k).collect();
        Reads { fetches, at, values: vec![0.0; n], slot, fetch_of, carried }
    }

    /// Before a step: makes the get calls whose values the step takes before it reads them
    /// itself ([`Reads::new`]) where they did not read in the step before, or their instance
    /// was set since (the exchange before a row sets inputs and sets them back; every call
    /// that may change an instance's inputs counts: [`Slave::input_changes`]).
    #[inline(always)]
    pub(super) fn carry_over(&mut self, slaves: &mut [Slave]) -> Result<(), Error> {
        for &k in &self.carried {
            let Some(f) = self.fetches.get_mut(k) else { return Err(unplanned()) };
            if f.read_at != slaves.get(f.slave).map(Slave::input_changes) {
                f.run(slaves, &mut self.values)?;
            }
        }
        Ok(())
    }

    /// Makes the get calls of position `n`.
    #[inline(always)]
    pub(super) fn fetch(&mut self, n: usize, slaves: &mut [Slave]) -> Result<(), Error> {
        let range = self.at.get(n).cloned().unwrap_or_default();
        for f in self.fetches.get_mut(range).unwrap_or_default() {
            f.run(slaves, &mut self.values)?;
        }
        Ok(())
    }

    /// The value of source `k`, `from` (fetched, or read now).
    #[inline]
    pub(super) fn value(&self, k: usize, from: Port, slaves: &mut [Slave]) -> Result<f64, Error> {
        match self.slot.get(k).copied().flatten() {
            Some(i) => Ok(self.values.get(i).copied().unwrap_or(f64::NAN)),
            None => read(slaves, from),
        }
    }
}

/// The sources of an exchange that reads them as it goes ([`super::Exchange::run`]): a source's
/// value read when first needed after its instance was last set, with every other value of its
/// type that instance gives to a link, in one call; the same values as one by one (nothing is set
/// into the instance in between: see the module's head).
pub(super) struct OnDemand {
    reads: Reads,
    /// For each fetch: the count of sets into its instance when it read (see
    /// [`OnDemand::value`]), `None`: not yet.
    read_at: Vec<Option<u64>>,
}

impl OnDemand {
    pub(super) fn new(sources: &[Port], slaves: &[Slave]) -> OnDemand {
        let reads = Reads::new(sources, slaves, &[((0..sources.len()).collect(), None)], &vec![true; sources.len()]);
        OnDemand { read_at: vec![None; reads.fetches.len()], reads }
    }

    /// Forgets every value read (the instances step between exchanges).
    pub(super) fn forget(&mut self) {
        self.read_at.iter_mut().for_each(|r| *r = None);
    }

    /// The value of source `k`, `from`, whose instance has been set `sets[from.slave]` times
    /// since [`OnDemand::forget`]: read again only if that count moved since it was read.
    #[inline]
    pub(super) fn value(&mut self, k: usize, from: Port, slaves: &mut [Slave], sets: &[u64]) -> Result<f64, Error> {
        let (Some(Some(f)), Some(Some(i))) = (self.reads.fetch_of.get(k), self.reads.slot.get(k)) else { return read(slaves, from) };
        let now = sets.get(from.slave).copied();
        let (Some(fetch), Some(at)) = (self.reads.fetches.get_mut(*f), self.read_at.get_mut(*f)) else { return Err(unplanned()) };
        if *at != now {
            fetch.run(slaves, &mut self.reads.values)?;
            *at = now;
        }
        Ok(self.reads.values.get(*i).copied().unwrap_or(f64::NAN))
    }
}

/// The inputs of one instance set in one call per type: one `fmi2SetReal`, one
/// `fmi2SetInteger` (FMI 2.0's Enumerations too) and one `fmi2SetBoolean` (FMI 3.0:
/// `fmi3SetFloat64`, `fmi3SetInt32`, `fmi3SetBoolean`), the other types (FMI 3.0's sized
/// integers, Float32 and Enumerations) one by one. Each input gets the value it got link by
/// link, and the order of the sets does not matter: between two steps an FMU takes the inputs
/// of one instant together, in no order (docs/fmus.md).
pub(super) struct Sets {
    slave: usize,
    /// The links into the instance by type: its Reals, then Integers, Booleans, those set alone
    /// (`ends`: where the Reals, the Integers and the Booleans end), their destinations' value
    /// references, their values.
    links: Vec<usize>,
    vrs: Vec<u32>,
    values: Vec<f64>,
    ends: [usize; 3],
    /// The types that have values (their index in [`Moved`]) and where their values lie.
    parts: Vec<(usize, Range<usize>)>,
    /// The Integers' and the Booleans' values as their calls take them.
    ints: Vec<i32>,
    bools: Vec<i32>,
    /// The place of each value's source in the [`Reads`] planned with these, if every link is
    /// plain: its source fetched there, no transformation (the value set is the value read), no
    /// Enumeration source (whose value is checked against its items link by link).
    src: Option<Vec<usize>>,
    /// The instance's [`Slave::input_changes`] after the last calls (`None`: no call yet, or
    /// `values` no longer those the inputs hold): a type whose values are those of the last
    /// calls (`values` held them), bit for bit, with no other call in between that may have
    /// changed the inputs, is not set again (its inputs hold them).
    changes: Option<u64>,
}

/// The types ([`Sets::ends`]: Reals, Integers, Booleans) whose values moved, bit for bit (a 0
/// where -0.0 was is a move); the fourth, those set alone, always set.
type Moved = [bool; 4];

/// Puts `read[src[j]]` into `values[j]`, comparing it, bit for bit, with the value it replaces
/// (one pass with no branch per value, the copy, the comparison and the finiteness test in
/// it): whether one moved and, tested where `FINITE`, whether every one is a finite number;
/// `None`: a place not in `read`.
#[inline(always)]
fn take<const FINITE: bool>(values: &mut [f64], src: &[usize], read: &[f64]) -> Option<(bool, bool)> {
    // (v - v is 0 for a finite number, NaN for an infinity or a NaN; a sum of them is 0 or NaN:
    // two instructions a value where the test of the exponent's bits takes six)
    let (mut diff, mut nan) = (0u64, 0.0f64);
    for (x, &i) in values.iter_mut().zip(src) {
        let v = *read.get(i)?;
        diff |= x.to_bits() ^ v.to_bits();
        if FINITE {
            #[expect(clippy::eq_op, reason = "v - v is the test: 0 for a finite number, NaN otherwise")]
            let zero = v - v;
            nan += zero;
        }
        *x = v;
    }
    Some((diff != 0, nan == 0.0))
}

impl Sets {
    /// The sets of `into` (indices into `links`, all of them into instance `slave`), their
    /// sources read by `reads`.
    fn new(slave: usize, links: &[Link], into: &[usize], slaves: &[Slave], reads: &Reads) -> Sets {
        let group = |k: usize| slaves.get(slave).and_then(|sl| Group::of(links[k].to.kind, sl));
        let mut by_type: Vec<usize> = Vec::with_capacity(into.len());
        let mut ends = [0; 3];
        for (end, g) in ends.iter_mut().zip([Group::Real, Group::Integer, Group::Boolean]) {
            by_type.extend(into.iter().filter(|&&k| group(k) == Some(g)));
            *end = by_type.len();
        }
        by_type.extend(into.iter().filter(|&&k| group(k).is_none()));
        let vrs = by_type.iter().map(|&k| links[k].to.vr).collect();
        let (ints, bools) = (vec![0; ends[1] - ends[0]], vec![0; ends[2] - ends[1]]);
        let src = by_type.iter().map(|&k| reads.slot.get(k).copied().flatten().filter(|_| links[k].transformation.is_none() && links[k].items.is_none())).collect();
        let bounds = [0, ends[0], ends[1], ends[2], by_type.len()];
        let parts = (0..4).map(|g| (g, bounds[g]..bounds[g + 1])).filter(|(_, range)| !range.is_empty()).collect();
        Sets { slave, values: vec![0.0; by_type.len()], changes: None, links: by_type, vrs, ends, parts, ints, bools, src }
    }

    /// Sets the destination of every link `k` of these to `value(k)` (as [`Slave::set_number`]
    /// sets it), in one call per type.
    #[inline(always)]
    fn set_with(&mut self, links: &mut [Link], slaves: &mut [Slave], mut value: impl FnMut(usize, &mut [Link], &mut [Slave]) -> Result<f64, Error>) -> Result<(), Error> {
        let mut moved: Moved = [false; 4];
        for (j, (&k, x)) in self.links.iter().zip(self.values.iter_mut()).enumerate() {
            let v = match value(k, links, slaves) {
                Ok(v) => v,
                Err(e) => {
                    // (the values held are no longer those the inputs hold)
                    self.changes = None;
                    return Err(e);
                }
            };
            if let Some(m) = moved.get_mut(self.ends.iter().filter(|&&end| j >= end).count()) {
                *m |= x.to_bits() != v.to_bits();
            }
            *x = v;
        }
        self.call(links, slaves, moved)
    }

    /// With every link plain, takes the values read (`read`, the [`Reads`]' values), as
    /// [`Sets::set_with`] would, but for the links' `last` (see [`Sets::sync_last`]): the types
    /// whose values moved; `None` where a link is not plain or a value is not a finite number,
    /// for [`Sets::set_with`] to say which (the values held then are no longer those the inputs
    /// hold: the next calls set every type).
    #[inline(always)]
    fn take_read(&mut self, read: &[f64]) -> Option<Moved> {
        let moved = self.take_each::<true>(read);
        if moved.is_none() && self.src.is_some() {
            self.changes = None;
        }
        moved
    }

    /// [`Sets::take_read`] where the caller checked that every value read is a finite number.
    #[inline(always)]
    fn take_finite(&mut self, read: &[f64]) -> Option<Moved> {
        self.take_each::<false>(read)
    }

    /// [`Sets::take_read`]'s values, type by type, tested for finiteness where `FINITE`.
    #[inline(always)]
    fn take_each<const FINITE: bool>(&mut self, read: &[f64]) -> Option<Moved> {
        let src = self.src.as_deref()?;
        let mut moved: Moved = [false; 4];
        let mut finite = true;
        for (g, range) in &self.parts {
            let (x, f) = take::<FINITE>(self.values.get_mut(range.clone())?, src.get(range.clone())?, read)?;
            *moved.get_mut(*g)? = x;
            finite &= f;
        }
        finite.then_some(moved)
    }

    /// Sets each link's `last` to the value these last set (see [`Sets::take_read`], which
    /// leaves it: read only by the exchange before a row).
    fn sync_last(&self, links: &mut [Link]) {
        for (&k, &x) in self.links.iter().zip(&self.values) {
            if let Some(l) = links.get_mut(k) {
                l.last = Some(x);
            }
        }
    }

    /// The set calls of the values held, but those of a type whose inputs hold them already
    /// (see `set`).
    #[inline(always)]
    fn call(&mut self, links: &[Link], slaves: &mut [Slave], moved: Moved) -> Result<(), Error> {
        let [r, i, b] = self.ends;
        let Some(s) = slaves.get_mut(self.slave) else { return Err(unplanned()) };
        let fresh = self.changes != Some(s.input_changes());
        // (most steps of most instances: their inputs hold these values already, no call)
        if !fresh && !(moved[0] | moved[1] | moved[2]) && b == self.links.len() {
            return Ok(());
        }
        let reals = r > 0 && (fresh || moved[0]);
        let integers = i > r && (fresh || moved[1]);
        let booleans = b > i && (fresh || moved[2]);
        if reals {
            s.set_real(self.vrs.get(..r).unwrap_or_default(), self.values.get(..r).unwrap_or_default())?;
        }
        if integers {
            for ((&k, &v), x) in self.links.get(r..i).unwrap_or_default().iter().zip(self.values.get(r..i).unwrap_or_default()).zip(self.ints.iter_mut()) {
                let to = links[k].to;
                *x = s.integer_of(to.vr, to.kind, v)?;
            }
            s.set_discrete(false, self.vrs.get(r..i).unwrap_or_default(), &self.ints)?;
        }
        if booleans {
            for (&v, x) in self.values.get(i..b).unwrap_or_default().iter().zip(self.bools.iter_mut()) {
                *x = i32::from(v != 0.0);
            }
            s.set_discrete(true, self.vrs.get(i..b).unwrap_or_default(), &self.bools)?;
        }
        // (the types set one by one: FMI 3.0's sized integers, Float32 and Enumerations)
        if b < self.links.len() {
            for (&k, &v) in self.links.get(b..).unwrap_or_default().iter().zip(self.values.get(b..).unwrap_or_default()) {
                write(slaves, links[k].to, v)?;
            }
        }
        self.changes = slaves.get(self.slave).map(Slave::input_changes);
        Ok(())
    }
}

/// The inputs of one component in a Gauss-Seidel step, set in one call per type ([`Sets`]),
/// the source values from [`Reads`]. The same values as link by link: the sources are other
/// instances, whose outputs do not depend on this component's inputs (a component fed by itself
/// keeps the link-by-link path).
pub(super) struct InputPlan {
    sets: Sets,
}

impl InputPlan {
    /// The plan of component `i`, whose links are `all_in` (indices into `links`, in their
    /// order), if every one of them comes from another component.
    pub(super) fn new(i: usize, links: &[Link], all_in: &[usize], slaves: &[Slave], reads: &Reads) -> Option<InputPlan> {
        if all_in.iter().any(|&k| links[k].from.slave == i) {
            return None;
        }
        Some(InputPlan { sets: Sets::new(i, links, all_in, slaves, reads) })
    }

    /// Sets the component's inputs from `reads` (fetched at its position in the step).
    #[inline(always)]
    pub(super) fn set_inputs(&mut self, system: &System, slaves: &mut [Slave], links: &mut [Link], reads: &Reads, stepped: &[bool], extrapolate: bool) -> Result<(), Error> {
        // (the values read are the values set where nothing is extrapolated)
        if !extrapolate
            && let Some(moved) = self.sets.take_read(&reads.values)
        {
            return self.sets.call(links, slaves, moved);
        }
        self.set_each(system, slaves, links, reads, stepped, extrapolate)
    }

    /// Sets the links' `last` to the values set (before an exchange reads them).
    pub(super) fn sync_last(&self, links: &mut [Link]) {
        self.sets.sync_last(links);
    }

    /// [`InputPlan::set_inputs`] link by link: each value extrapolated where asked, or the
    /// error that one is not a finite number.
    #[inline(never)]
    fn set_each(&mut self, system: &System, slaves: &mut [Slave], links: &mut [Link], reads: &Reads, stepped: &[bool], extrapolate: bool) -> Result<(), Error> {
        self.sets.set_with(links, slaves, |k, links, slaves| {
            let v = reads.value(k, links[k].from, slaves)?;
            let l = &mut links[k];
            let v = l.passed(v, system, slaves)?;
            let x = if extrapolate && !stepped[l.from.slave] {
                l.remember(v);
                l.extrapolated(v)
            } else {
                v
            };
            l.last = Some(x);
            Ok(x)
        })
    }
}

/// The sets of a Jacobi pass: for each instance with inputs, one call per type ([`Sets`]).
pub(super) struct Writes {
    sets: Vec<Sets>,
}

impl Writes {
    pub(super) fn new(links: &[Link], slaves: &[Slave], reads: &Reads) -> Writes {
        let mut into: Vec<Vec<usize>> = vec![Vec::new(); slaves.len()];
        for (k, l) in links.iter().enumerate() {
            if let Some(v) = into.get_mut(l.to.slave) {
                v.push(k);
            }
        }
        let sets = into.iter().enumerate().filter(|(_, ks)| !ks.is_empty()).map(|(i, ks)| Sets::new(i, links, ks, slaves, reads)).collect();
        Writes { sets }
    }

    /// Whether every link is plain (see [`Sets::take_read`]).
    fn plain(&self) -> bool {
        self.sets.iter().all(|s| s.src.is_some())
    }

    /// Sets every link's destination to `held[k]`.
    pub(super) fn set(&mut self, slaves: &mut [Slave], links: &mut [Link], held: &[f64]) -> Result<(), Error> {
        for sets in &mut self.sets {
            sets.set_with(links, slaves, |k, _, _| Ok(held.get(k).copied().unwrap_or(f64::NAN)))?;
        }
        Ok(())
    }
}

/// A Jacobi pass's calls, planned once, and the values it passes (one per link).
pub(super) struct Pass {
    pub(super) reads: Reads,
    pub(super) writes: Writes,
    pub(super) held: Vec<f64>,
}

impl Pass {
    /// The pass of `links`: every source read at once, every destination set.
    pub(super) fn new(links: &[Link], slaves: &[Slave]) -> Pass {
        let sources: Vec<Port> = links.iter().map(|l| l.from).collect();
        let reads = Reads::new(&sources, slaves, &[((0..links.len()).collect(), None)], &vec![true; links.len()]);
        let writes = Writes::new(links, slaves, &reads);
        Pass { reads, writes, held: vec![0.0; links.len()] }
    }

    /// Sets the links' `last` to the values set (see [`Sets::sync_last`]).
    pub(super) fn sync_last(&self, links: &mut [Link]) {
        self.writes.sets.iter().for_each(|s| s.sync_last(links));
    }

    /// With every link plain and every value read a finite number, sets the values read (the
    /// values [`Writes::set`] would set from `held`); `false` (nothing set) otherwise.
    pub(super) fn set_read(&mut self, slaves: &mut [Slave], links: &mut [Link]) -> Result<bool, Error> {
        // (every value read feeds a link: one that is not finite is reported link by link)
        if !self.writes.plain() || !self.reads.values.iter().fold(true, |ok, v| ok & v.is_finite()) {
            return Ok(false);
        }
        for sets in &mut self.writes.sets {
            let Some(moved) = sets.take_finite(&self.reads.values) else { return Err(unplanned()) };
            sets.call(links, slaves, moved)?;
        }
        Ok(true)
    }
}
