//! The distribution n(x, t) of attached cross-bridges on a grid that moves with the filaments,
//! and its update along the characteristics of eq. 3.7.
//!
//! Eq. 3.7 says that along a characteristic, a bridge whose stretch changes as dx/dt = −v_s
//! (v_s the shortening velocity), n obeys the ODE `dn/dt = f(x)(q·N − n) − g(x)·n`, with N
//! scaled by the activation q(t). The grid is made of those characteristics: every cell moves
//! with the filaments, so transport is exact for any step, without numerical diffusion and
//! without a CFL condition. Each cell carries its average of n. Over a step, a cell's average
//! relaxes exponentially with the rates averaged over the cell and the step:
//! `n ← n_eq + (n − n_eq)·exp(−(f̄ + ḡ)τ)`, `n_eq = f̄·q/(f̄ + ḡ)`. f and g are linear between
//! breakpoints, so these averages are exact (midpoint values away from breakpoints; split
//! integrals near them), and a cell sliding across the jump of f at h sees a rate that changes
//! continuously. Each update is a convex combination of n and n_eq ∈ [0, q], so 0 ≤ n ≤ N holds
//! unconditionally. Cells that slide out of the grid at one end re-enter at the other end
//! empty; the bridges they carried are checked against a tolerance (the grid must be long
//! enough for the motion), which makes the truncation of the x-axis a checked error.
//!
//! n is stored per unit N (so 0 ≤ n ≤ 1), as a density over x.

use serde::{Deserialize, Serialize};

use crate::error::{require_in_range, Error, Result};

use super::rates::RateFunctions;

/// Breakpoints closer than this fraction of Δx to a cell edge count as on the edge.
const EDGE_TOLERANCE: f64 = 1e-9;

/// Fewest cells the grid must put between two consecutive breakpoints of the rates.
pub const MIN_CELLS_PER_RATE_SEGMENT: f64 = 4.0;

/// The grid as written in a problem file: cells of width Δx whose edges are the multiples of
/// Δx, covering [x_min, x_max] (rounded outward to edges). Every breakpoint of the rates must
/// be a cell edge: a jump of f (at h) then never splits a cell of the isometric state, which
/// keeps that state exact and the quadrature of eq. 3.8 second order.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GridSpec {
    /// Lower end (compressed bridges), length unit of x.
    pub x_min: f64,
    /// Upper end (stretched bridges).
    pub x_max: f64,
    /// Δx.
    pub cell_width: f64,
    /// Largest attached fraction n/N allowed to leave the grid at an end (default 1e-6).
    #[serde(default = "GridSpec::default_outflow_tolerance")]
    pub outflow_tolerance: f64,
}

impl GridSpec {
    fn default_outflow_tolerance() -> f64 {
        1e-6
    }

    /// A grid specification with the default outflow tolerance.
    pub fn new(x_min: f64, x_max: f64, cell_width: f64) -> Self {
        Self {
            x_min,
            x_max,
            cell_width,
            outflow_tolerance: Self::default_outflow_tolerance(),
        }
    }

    /// Checks the grid against the rates and builds it: finite ends, every breakpoint of f
    /// and g strictly inside and on a cell edge, and at least [`MIN_CELLS_PER_RATE_SEGMENT`]
    /// cells between consecutive breakpoints. Fields are named under `prefix`.
    pub fn resolve(&self, prefix: &str, rates: &RateFunctions) -> Result<Grid> {
        let dx = self.cell_width;
        crate::error::require_positive(&format!("{prefix}.cell_width"), dx)?;
        if !(self.x_min.is_finite() && self.x_max.is_finite() && self.x_max > self.x_min) {
            return Err(Error::invalid(
                format!("{prefix}.x_max"),
                format!(
                    "the grid needs finite x_min < x_max, got x_min = {}, x_max = {}",
                    self.x_min, self.x_max
                ),
            ));
        }
        require_in_range(
            &format!("{prefix}.outflow_tolerance"),
            self.outflow_tolerance,
            0.0,
            1.0,
        )?;
        let lower_index = snapped(self.x_min / dx).floor();
        let upper_index = snapped(self.x_max / dx).ceil();
        let cells = upper_index - lower_index;
        if !(2.0..=1e7).contains(&cells) {
            return Err(Error::invalid(
                format!("{prefix}.cell_width"),
                format!("gives {cells} cells on [x_min, x_max]; need 2 to 1e7"),
            ));
        }
        let breakpoints = rates.breakpoints();
        let grid = Grid {
            lower: lower_index * dx,
            cell_width: dx,
            cells: cells as usize,
            outflow_tolerance: self.outflow_tolerance,
            breakpoints: breakpoints.clone().into(),
        };
        let (first, last) = (breakpoints[0], breakpoints[breakpoints.len() - 1]);
        // Two cells of margin: the grid drifts by up to Δx/2, and cells entering the grid
        // empty must do so where nothing attaches.
        if first <= grid.lower + 2.0 * dx {
            return Err(Error::invalid(
                format!("{prefix}.x_min"),
                format!(
                    "must lie at least 2 cells below every breakpoint of the rates (the lowest \
                     is x = {first}), got {}",
                    self.x_min
                ),
            ));
        }
        if last >= grid.upper() - 2.0 * dx {
            return Err(Error::invalid(
                format!("{prefix}.x_max"),
                format!(
                    "must lie at least 2 cells above every breakpoint of the rates (the \
                     highest is x = {last}), got {}",
                    self.x_max
                ),
            ));
        }
        for &b in &breakpoints {
            let edges = b / dx;
            if (edges - edges.round()).abs() > 1e-6 {
                let span = last - first;
                return Err(Error::invalid(
                    format!("{prefix}.cell_width"),
                    format!(
                        "the rates change at x = {b}, which is not a cell edge (x/Δx = {edges:.4}); \
                         choose a cell width that divides every breakpoint, e.g. {}",
                        span / (span / dx).ceil()
                    ),
                ));
            }
        }
        for pair in breakpoints.windows(2) {
            let cells_between = (pair[1] - pair[0]) / dx;
            if cells_between < MIN_CELLS_PER_RATE_SEGMENT - 1e-9 {
                return Err(Error::invalid(
                    format!("{prefix}.cell_width"),
                    format!(
                        "grid too coarse: the rates change at x = {} and x = {}, which are \
                         {cells_between:.2} cells apart (Δx = {dx}); need at least \
                         {MIN_CELLS_PER_RATE_SEGMENT}, i.e. cell_width ≤ {}",
                        pair[0],
                        pair[1],
                        (pair[1] - pair[0]) / MIN_CELLS_PER_RATE_SEGMENT
                    ),
                ));
            }
        }
        Ok(grid)
    }
}

/// `value` rounded to the nearest integer when within 1e-9 of it (so that exact multiples
/// survive floating-point division).
fn snapped(value: f64) -> f64 {
    if (value - value.round()).abs() <= 1e-9 * value.abs().max(1.0) {
        value.round()
    } else {
        value
    }
}

/// A checked uniform grid (built by [`GridSpec::resolve`]), with the rates' breakpoints.
#[derive(Debug, Clone, PartialEq)]
pub struct Grid {
    lower: f64,
    cell_width: f64,
    cells: usize,
    outflow_tolerance: f64,
    breakpoints: std::sync::Arc<[f64]>,
}

impl Grid {
    /// Δx.
    pub fn cell_width(&self) -> f64 {
        self.cell_width
    }

    /// Number of cells.
    pub fn cells(&self) -> usize {
        self.cells
    }

    /// The lowest cell edge.
    pub fn lower(&self) -> f64 {
        self.lower
    }

    /// The highest cell edge.
    pub fn upper(&self) -> f64 {
        self.lower + self.cells as f64 * self.cell_width
    }

    /// The largest n/N allowed to leave the grid.
    pub fn outflow_tolerance(&self) -> f64 {
        self.outflow_tolerance
    }

    /// Centre of cell j of the unshifted grid.
    pub fn centre(&self, j: usize) -> f64 {
        self.lower + (j as f64 + 0.5) * self.cell_width
    }
}

/// Huxley's model: rates, their breakpoints, and the bridge stiffness of eq. 3.8.
#[derive(Debug, Clone, PartialEq)]
pub struct CrossBridgeModel {
    rates: RateFunctions,
    breakpoints: Vec<f64>,
    /// f and g as linear functions on each interval between breakpoints (the hot loops use
    /// these instead of dispatching on the rate kind for every cell).
    pieces: Vec<LinearPiece>,
    stiffness: f64,
}

/// f(x) = f0 + f1·x and g(x) = g0 + g1·x on one interval between breakpoints.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct LinearPiece {
    /// (intercept, slope) of f.
    pub attachment: [f64; 2],
    /// (intercept, slope) of g.
    pub detachment: [f64; 2],
}

impl LinearPiece {
    /// The line through the rates at two points of an interval where they are linear.
    fn through(rates: &RateFunctions, p: f64, q: f64) -> Self {
        let line = |fp: f64, fq: f64| {
            let slope = (fq - fp) / (q - p);
            [fp - slope * p, slope]
        };
        Self {
            attachment: line(rates.attachment(p), rates.attachment(q)),
            detachment: line(rates.detachment(p), rates.detachment(q)),
        }
    }

    fn at(&self, x: f64) -> (f64, f64) {
        (
            self.attachment[0] + self.attachment[1] * x,
            self.detachment[0] + self.detachment[1] * x,
        )
    }
}

impl CrossBridgeModel {
    /// A validated model; `stiffness` is k of eq. 3.8 with the bridge count N and density
    /// absorbed (force = k·∫x·n dx with n per unit N).
    pub fn new(rates: RateFunctions, stiffness: f64) -> Result<Self> {
        rates.validate("rates")?;
        crate::error::require_positive("stiffness", stiffness)?;
        let breakpoints = rates.breakpoints();
        let (first, last) = (breakpoints[0], breakpoints[breakpoints.len() - 1]);
        let scale = (last - first).max(1.0);
        let mut pieces = vec![LinearPiece::through(
            &rates,
            first - 2.0 * scale,
            first - scale,
        )];
        for pair in breakpoints.windows(2) {
            let width = pair[1] - pair[0];
            pieces.push(LinearPiece::through(
                &rates,
                pair[0] + 0.25 * width,
                pair[0] + 0.75 * width,
            ));
        }
        pieces.push(LinearPiece::through(
            &rates,
            last + scale,
            last + 2.0 * scale,
        ));
        Ok(Self {
            rates,
            breakpoints,
            pieces,
            stiffness,
        })
    }

    /// The linear pieces of f and g with their intervals (−∞ and +∞ at the ends).
    pub(crate) fn linear_pieces(&self) -> impl Iterator<Item = (f64, f64, LinearPiece)> + '_ {
        let count = self.pieces.len();
        self.pieces.iter().enumerate().map(move |(i, piece)| {
            let lower = if i == 0 {
                f64::NEG_INFINITY
            } else {
                self.breakpoints[i - 1]
            };
            let upper = if i + 1 == count {
                f64::INFINITY
            } else {
                self.breakpoints[i]
            };
            (lower, upper, *piece)
        })
    }

    /// Builds the grid `spec` for these rates (see [`GridSpec::resolve`]).
    pub fn grid(&self, spec: &GridSpec) -> Result<Grid> {
        spec.resolve("grid", &self.rates)
    }

    /// The rate functions.
    pub fn rates(&self) -> &RateFunctions {
        &self.rates
    }

    /// k of eq. 3.8.
    pub fn stiffness(&self) -> f64 {
        self.stiffness
    }

    /// The averages (f̄, ḡ) of f and g over [lower, lower + width], exact.
    pub(crate) fn mean_rates(&self, lower: f64, width: f64) -> (f64, f64) {
        let eps = EDGE_TOLERANCE * width;
        let upper = lower + width;
        if self
            .breakpoints
            .iter()
            .any(|&b| b > lower + eps && b < upper - eps)
        {
            let averages = self.cell_rates(lower, width);
            (averages.attachment, averages.detachment)
        } else {
            let middle = lower + 0.5 * width;
            (self.rates.attachment(middle), self.rates.detachment(middle))
        }
    }

    /// The averages of f, g and of the equilibrium fraction f/(f + g) over the stretches
    /// [lower, lower + width]. f and g are linear between breakpoints, so each piece
    /// contributes its length times its midpoint value; f/(f + g) by 3-point Gauss–Legendre.
    pub(crate) fn cell_rates(&self, lower: f64, width: f64) -> CellRates {
        let upper = lower + width;
        // A breakpoint within rounding of an edge is that edge (the grid puts them there).
        let eps = EDGE_TOLERANCE * width;
        let mut from = lower;
        let mut sum = CellRates::default();
        let mut piece = |a: f64, b: f64| {
            let (mid, half) = (0.5 * (a + b), 0.5 * (b - a));
            sum.attachment += (b - a) * self.rates.attachment(mid);
            sum.detachment += (b - a) * self.rates.detachment(mid);
            for (node, weight) in GAUSS_LEGENDRE_3 {
                let x = mid + half * node;
                let f = self.rates.attachment(x);
                let total = f + self.rates.detachment(x);
                if total > 0.0 {
                    sum.equilibrium += half * weight * f / total;
                }
            }
        };
        for &b in self
            .breakpoints
            .iter()
            .filter(|&&b| b > lower + eps && b < upper - eps)
        {
            piece(from, b);
            from = b;
        }
        piece(from, upper);
        sum.scaled(1.0 / width)
    }

    /// [`CrossBridgeModel::cell_rates`] averaged also over time while the cell's lower edge
    /// slides from `lower` to `lower + displacement` at constant speed. Between the positions
    /// where an edge meets a breakpoint the cell averages of f and g are quadratic in the
    /// position, so Simpson's rule on each such piece is exact for them.
    fn swept_rates(&self, lower: f64, width: f64, displacement: f64) -> CellRates {
        let (s0, s1) = if displacement > 0.0 {
            (0.0, displacement)
        } else {
            (displacement, 0.0)
        };
        let mut cuts: Vec<f64> = vec![s0];
        for &b in self.breakpoints.iter() {
            for s in [b - lower, b - lower - width] {
                if s > s0 && s < s1 {
                    cuts.push(s);
                }
            }
        }
        cuts.push(s1);
        cuts.sort_by(f64::total_cmp);
        let mut sum = CellRates::default();
        for pair in cuts.windows(2) {
            let (a, b) = (pair[0], pair[1]);
            let ends = self
                .cell_rates(lower + a, width)
                .plus(&self.cell_rates(lower + b, width));
            let middle = self.cell_rates(lower + 0.5 * (a + b), width).scaled(4.0);
            sum = sum.plus(&ends.plus(&middle).scaled((b - a) / 6.0));
        }
        sum.scaled(1.0 / (s1 - s0))
    }

    /// Integrates the cell average of eq. 3.7 along the characteristics for one step: the cell
    /// centred at `centre` (width Δx) slides by `displacement` in `duration`. Exponential
    /// integrator `n ← q·e + (n − q·e)·exp(−r·τ)` with the relaxation rate r = f + g and the
    /// equilibrium fraction e = f/(f + g) taken at the middle of the swept region where the
    /// rates are linear there. Where the swept region meets a breakpoint: moving, r = f̄ + ḡ and
    /// e = f̄/r with f̄, ḡ averaged exactly over the cell and the step (so the attachment
    /// source is exact); at rest, r = f̄ + ḡ and e = mean of f/(f + g) over the cell (so a cell
    /// straddling h relaxes to the exact cell average of q·f/(f + g)).
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn transfer(
        &self,
        n: f64,
        centre: f64,
        width: f64,
        displacement: f64,
        duration: f64,
        activation: f64,
        cache: &mut DecayCache,
    ) -> f64 {
        if duration <= 0.0 {
            return n;
        }
        let lower = centre - 0.5 * width + displacement.min(0.0);
        let upper = centre + 0.5 * width + displacement.max(0.0);
        let eps = EDGE_TOLERANCE * width;
        let near_breakpoint = self
            .breakpoints
            .iter()
            .any(|&b| b > lower + eps && b < upper - eps);
        let (rate, fraction) = if !near_breakpoint {
            // Linear rates over the whole swept region: the average is the value at its middle.
            let middle = centre + 0.5 * displacement;
            let f = self.rates.attachment(middle);
            let total = f + self.rates.detachment(middle);
            (total, if total > 0.0 { f / total } else { 0.0 })
        } else if displacement == 0.0 {
            // At rest the cell relaxes to the exact cell average of q·f/(f + g).
            let averages = self.cell_rates(centre - 0.5 * width, width);
            (
                averages.attachment + averages.detachment,
                averages.equilibrium,
            )
        } else {
            // Moving, the attachment source must be the exact mean of f.
            let averages = self.swept_rates(centre - 0.5 * width, width, displacement);
            let total = averages.attachment + averages.detachment;
            (
                total,
                if total > 0.0 {
                    averages.attachment / total
                } else {
                    0.0
                },
            )
        };
        relax(n, rate, fraction, duration, activation, cache)
    }
}

/// `n ← q·e + (n − q·e)·exp(−r·τ)`, the exact solution of dn/dt = r·(q·e − n) over τ.
#[inline]
fn relax(
    n: f64,
    rate: f64,
    fraction: f64,
    duration: f64,
    activation: f64,
    cache: &mut DecayCache,
) -> f64 {
    if fraction == 0.0 {
        if n == 0.0 || rate == 0.0 {
            return n;
        }
        return n * cache.decay(rate * duration);
    }
    let equilibrium = fraction * activation;
    equilibrium + (n - equilibrium) * (-rate * duration).exp()
}

/// Walks cells in increasing x and tells, for each, whether the stretches it covers meet a
/// breakpoint, or else which linear piece of the rates holds there.
struct PieceWalker<'a> {
    breakpoints: &'a [f64],
    next: usize,
    eps: f64,
}

impl<'a> PieceWalker<'a> {
    fn new(model: &'a CrossBridgeModel, width: f64) -> Self {
        Self {
            breakpoints: &model.breakpoints,
            next: 0,
            eps: EDGE_TOLERANCE * width,
        }
    }

    /// For the region [lower, upper] (regions must come with non-decreasing `lower`): the
    /// index of the linear piece containing it, or `None` if a breakpoint lies inside.
    #[inline]
    fn piece(&mut self, lower: f64, upper: f64) -> Option<usize> {
        while self.next < self.breakpoints.len() && self.breakpoints[self.next] <= lower + self.eps
        {
            self.next += 1;
        }
        if self.next < self.breakpoints.len() && self.breakpoints[self.next] < upper - self.eps {
            None
        } else {
            Some(self.next)
        }
    }
}

/// Nodes and weights of 3-point Gauss–Legendre quadrature on [−1, 1].
const GAUSS_LEGENDRE_3: [(f64, f64); 3] = [
    (-0.774_596_669_241_483_4, 5.0 / 9.0),
    (0.0, 8.0 / 9.0),
    (0.774_596_669_241_483_4, 5.0 / 9.0),
];

/// Averages of the rates over a cell (and a step).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub(crate) struct CellRates {
    /// Mean f.
    pub attachment: f64,
    /// Mean g.
    pub detachment: f64,
    /// Mean f/(f + g) (0 where f + g = 0).
    pub equilibrium: f64,
}

impl CellRates {
    fn plus(&self, other: &Self) -> Self {
        Self {
            attachment: self.attachment + other.attachment,
            detachment: self.detachment + other.detachment,
            equilibrium: self.equilibrium + other.equilibrium,
        }
    }

    fn scaled(&self, factor: f64) -> Self {
        Self {
            attachment: self.attachment * factor,
            detachment: self.detachment * factor,
            equilibrium: self.equilibrium * factor,
        }
    }
}

/// Remembers the last exp(−r·τ): runs of cells with the same constant rate (g2 for x < 0)
/// then cost one exponential per step. Exact reuse only, so results do not depend on it.
#[derive(Debug, Default)]
pub(crate) struct DecayCache {
    argument: f64,
    value: f64,
}

impl DecayCache {
    fn decay(&mut self, argument: f64) -> f64 {
        if argument != self.argument || self.value == 0.0 {
            self.argument = argument;
            self.value = (-argument).exp();
        }
        self.value
    }
}

/// The integrals of a distribution over x, per unit N (see the methods of the same names).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Integrals {
    /// ∫ x·n dx.
    pub stretch_moment: f64,
    /// ∫ n dx.
    pub attached_amount: f64,
    /// ∫ g·n dx.
    pub detachment_flux: f64,
    /// ∫ f·(q − n) dx.
    pub attachment_flux: f64,
}

/// n(x, t) on a grid moving with the filaments: cell j's centre is
/// `x_min + (j + ½)Δx + offset`, |offset| ≤ Δx/2.
#[derive(Debug, Clone, PartialEq)]
pub struct Distribution {
    grid: Grid,
    attached: Vec<f64>,
    offset: f64,
}

impl Distribution {
    /// No bridge attached.
    pub fn relaxed(grid: &Grid) -> Self {
        Self {
            grid: grid.clone(),
            attached: vec![0.0; grid.cells()],
            offset: 0.0,
        }
    }

    /// The isometric steady state at activation q: n = q·f/(f + g) at every cell centre.
    pub fn isometric(model: &CrossBridgeModel, grid: &Grid, activation: f64) -> Self {
        let mut distribution = Self::relaxed(grid);
        let dx = grid.cell_width();
        for j in 0..grid.cells() {
            let rates = model.cell_rates(distribution.centre(j) - 0.5 * dx, dx);
            distribution.attached[j] = activation * rates.equilibrium;
        }
        distribution
    }

    /// Builds a distribution from values at the unshifted cell centres (offset 0).
    pub(crate) fn from_values(grid: &Grid, attached: Vec<f64>) -> Self {
        Self {
            grid: grid.clone(),
            attached,
            offset: 0.0,
        }
    }

    /// A distribution with n/N = `attached[j]` at the centre of cell j of `grid`; each value
    /// must lie in [0, 1].
    pub fn from_attached(grid: &Grid, attached: Vec<f64>) -> Result<Self> {
        if attached.len() != grid.cells() {
            return Err(Error::invalid(
                "attached",
                format!(
                    "needs {} values (one per cell), got {}",
                    grid.cells(),
                    attached.len()
                ),
            ));
        }
        for (j, &n) in attached.iter().enumerate() {
            require_in_range(&format!("attached[{j}]"), n, 0.0, 1.0)?;
        }
        Ok(Self::from_values(grid, attached))
    }

    /// The grid.
    pub fn grid(&self) -> &Grid {
        &self.grid
    }

    /// n/N at the cell centres, lowest x first.
    pub fn attached(&self) -> &[f64] {
        &self.attached
    }

    /// Centre of cell j.
    pub fn centre(&self, j: usize) -> f64 {
        self.grid.centre(j) + self.offset
    }

    /// Σ_j φ(cell j)·Δx over the cells, φ given the cell's lower edge and its n.
    fn cell_sum(&self, integrand: impl Fn(f64, f64) -> f64) -> f64 {
        let dx = self.grid.cell_width;
        let mut sum = 0.0;
        for (j, &n) in self.attached.iter().enumerate() {
            sum += integrand(self.centre(j) - 0.5 * dx, n);
        }
        sum * dx
    }

    /// ∫ x·n dx / N (eq. 3.8 without k): Σ x_j·n_j·Δx over cell centres x_j and cell averages
    /// n_j, second order.
    pub fn stretch_moment(&self) -> f64 {
        let half = 0.5 * self.grid.cell_width;
        self.cell_sum(|lower, n| (lower + half) * n)
    }

    /// ∫ x²·n dx / N (cell averages; the second moment of Zahalak's model).
    pub fn integral_of_square_stretch(&self) -> f64 {
        let (half, dx) = (0.5 * self.grid.cell_width, self.grid.cell_width);
        // ∫ over a cell of x² = Δx·(x_c² + Δx²/12).
        self.cell_sum(|lower, n| ((lower + half).powi(2) + dx * dx / 12.0) * n)
    }

    /// ∫ n dx / N, the amount of attached bridges (proportional to the bridges' stiffness).
    pub fn attached_amount(&self) -> f64 {
        self.cell_sum(|_, n| n)
    }

    /// ∫ g·n dx / N, the detachment flux (cycles per unit time per unit bridge density), with
    /// g averaged over each cell.
    pub fn detachment_flux(&self, model: &CrossBridgeModel) -> f64 {
        let dx = self.grid.cell_width;
        self.cell_sum(|lower, n| {
            if n == 0.0 {
                0.0
            } else {
                model.mean_rates(lower, dx).1 * n
            }
        })
    }

    /// ∫ f·(q − n) dx / N, the attachment flux at activation q, with f averaged over each cell.
    pub fn attachment_flux(&self, model: &CrossBridgeModel, activation: f64) -> f64 {
        let dx = self.grid.cell_width;
        self.cell_sum(|lower, n| model.mean_rates(lower, dx).0 * (activation - n))
    }

    /// All four integrals of [`Integrals`] in one pass over the cells.
    pub fn integrals(&self, model: &CrossBridgeModel, activation: f64) -> Integrals {
        let dx = self.grid.cell_width;
        let mut sums = Integrals::default();
        let mut walker = PieceWalker::new(model, dx);
        for (j, &n) in self.attached.iter().enumerate() {
            let centre = self.centre(j);
            let (lower, upper) = (centre - 0.5 * dx, centre + 0.5 * dx);
            let (f, g) = match walker.piece(lower, upper) {
                Some(piece) => model.pieces[piece].at(centre),
                None => model.mean_rates(lower, dx),
            };
            sums.stretch_moment += centre * n;
            sums.attached_amount += n;
            sums.detachment_flux += g * n;
            sums.attachment_flux += f * (activation - n);
        }
        Integrals {
            stretch_moment: sums.stretch_moment * dx,
            attached_amount: sums.attached_amount * dx,
            detachment_flux: sums.detachment_flux * dx,
            attachment_flux: sums.attachment_flux * dx,
        }
    }

    /// Advances by `duration` while the filaments slide so that every bridge's stretch changes
    /// by `displacement` (= −∫v_s dt, negative when shortening), at activation `activation`
    /// (the midpoint value over the step). `time` is used in error messages only.
    pub fn advance(
        &mut self,
        model: &CrossBridgeModel,
        displacement: f64,
        duration: f64,
        activation: f64,
        time: f64,
    ) -> Result<()> {
        self.react_along_paths(model, displacement, duration, activation);
        self.shift(displacement, time, true)
    }

    /// [`Distribution::advance`] without the outflow check (for trial steps of a search).
    pub(crate) fn advance_unchecked(
        &mut self,
        model: &CrossBridgeModel,
        displacement: f64,
        duration: f64,
        activation: f64,
    ) {
        self.react_along_paths(model, displacement, duration, activation);
        // Cannot fail without the check.
        let _ = self.shift(displacement, 0.0, false);
    }

    fn react_along_paths(
        &mut self,
        model: &CrossBridgeModel,
        displacement: f64,
        duration: f64,
        activation: f64,
    ) {
        if duration <= 0.0 {
            return;
        }
        let mut cache = DecayCache::default();
        let dx = self.grid.cell_width;
        let (below, above) = (displacement.min(0.0), displacement.max(0.0));
        let mut walker = PieceWalker::new(model, dx);
        for j in 0..self.attached.len() {
            let centre = self.centre(j);
            let n = self.attached[j];
            let swept = (centre - 0.5 * dx + below, centre + 0.5 * dx + above);
            self.attached[j] = match walker.piece(swept.0, swept.1) {
                // Linear rates over the swept region: the same update as `transfer`'s first
                // branch, without dispatching on the rate kind.
                Some(piece) => {
                    let (f, g) = model.pieces[piece].at(centre + 0.5 * displacement);
                    let total = f + g;
                    let fraction = if total > 0.0 { f / total } else { 0.0 };
                    relax(n, total, fraction, duration, activation, &mut cache)
                }
                None => model.transfer(
                    n,
                    centre,
                    dx,
                    displacement,
                    duration,
                    activation,
                    &mut cache,
                ),
            };
        }
    }

    /// Moves the cell centres by `displacement` and re-indexes the cells that left the grid,
    /// checking (if `check`) that they carried no more than the outflow tolerance.
    fn shift(&mut self, displacement: f64, time: f64, check: bool) -> Result<()> {
        let dx = self.grid.cell_width();
        let moved = self.offset + displacement;
        let whole_cells = (moved / dx).round();
        self.offset = moved - whole_cells * dx;
        let cells = self.attached.len();
        let count = (whole_cells.abs() as usize).min(cells);
        if count == 0 {
            return Ok(());
        }
        let leaving = if whole_cells > 0.0 {
            &self.attached[cells - count..]
        } else {
            &self.attached[..count]
        };
        let largest = leaving.iter().fold(0.0f64, |m, &n| m.max(n));
        if check && largest > self.grid.outflow_tolerance() {
            let (field, end) = if whole_cells > 0.0 {
                ("grid.x_max", self.grid.upper())
            } else {
                ("grid.x_min", self.grid.lower())
            };
            return Err(Error::invalid(
                field,
                format!(
                    "grid too short for the motion: attached bridges (n = {largest:.3e} N, more \
                     than outflow_tolerance = {:e}) leave the grid at x = {end} at t = {time} s; \
                     extend the grid beyond {end}",
                    self.grid.outflow_tolerance()
                ),
            ));
        }
        if whole_cells > 0.0 {
            self.attached.rotate_right(count);
            self.attached[..count].fill(0.0);
        } else {
            self.attached.rotate_left(count);
            self.attached[cells - count..].fill(0.0);
        }
        Ok(())
    }
}
