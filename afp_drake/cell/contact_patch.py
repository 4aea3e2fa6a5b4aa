"""Where the roller actually touches the part, and how hard: the hydroelastic contact.

The roller is compliant: pressing at 10 N it flattens by about half a millimetre, so the
contact frame C (on the undeformed roller surface) sits that far inside the part. Where
the tow is laid is the contact patch, which for a compliant roller on a rigid part lies
on the part's surface. Path RMSE is therefore measured at the patch's force-weighted
centroid when in contact, and at C in free motion (docs/design.md §6: "the roller contact point").

The force the part feels (docs/design.md §2: force metrics are computed from it, never from the
F/T reading) is the sum of the plant's `ContactResults` over the roller–part
hydroelastic contacts: the F/T sensor reads it only when nothing else acts on the head
(its inertia aside); a disturbance applied beyond the sensor, or the head's inertia in a
fast transient, separates the two.
"""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import Context, LeafSystem, ValueProducer


class ContactPatch(LeafSystem):
    """The actual contact point of the roller and the contact force on it.

    Inputs:
        contact_results (abstract): the plant's ContactResults.
        p_WC (3): the contact frame position (used when nothing touches), m.
        normal_W (3, optional): the part's outward unit surface normal at the contact
            (the AFP diagram connects the reference's, at the desired contact point; the
            same normal the F/T sensor's `normal_force` uses). Unconnected: the
            area-weighted mean normal of the contact surfaces.
    Outputs:
        patch (8): the four below packed, [p_contact_W, contact_area, contact_force_W,
            contact_normal_force] (one port for one logger).
        p_contact_W (3): centroid of the hydroelastic contact surfaces, weighted by the
            normal force of each; p_WC when there is no contact, m.
        contact_area (1): total area of the contact surfaces, m².
        contact_force_W (3): force the part exerts on the roller, world frame, N (sum over
            the roller–part contacts; zero out of contact).
        contact_normal_force (1): its component along the part's outward normal, N
            (positive when the roller presses on the part).
    Computed once per context change (the packed port into its own output, the four
    split ports from a cache entry they share).

    Args:
        plant: the finalized plant.
        roller_geometries: the roller's collision GeometryIds; contacts between one of them
            and a geometry in `part_geometries` count. Empty: every hydroelastic contact.
        part_geometries: the part's collision GeometryIds (empty: anything the roller
            touches).
    """

    def __init__(self, plant: MultibodyPlant, roller_geometries=(), part_geometries=()):
        super().__init__()
        self._roller = {int(g.get_value()) for g in roller_geometries}
        self._part = {int(g.get_value()) for g in part_geometries}
        self._results = self.DeclareAbstractInputPort(
            "contact_results", plant.get_contact_results_output_port().Allocate()
        )
        self._p_WC = self.DeclareVectorInputPort("p_WC", 3)
        self._normal = self.DeclareVectorInputPort("normal_W", 3)
        # [p_contact (3), area, F_W (3), f_n]
        self._cache = self.DeclareCacheEntry(
            "contact",
            ValueProducer(allocate=lambda: AbstractValue.Make(np.zeros(8)), calc=self._calc_cache),
            {self.all_input_ports_ticket()},
        )
        ticket = {self._cache.ticket()}
        # The packed port (the one a run logs) straight into its output: an output port
        # caches its value itself; the four split ports read the cache entry.
        self.DeclareVectorOutputPort(
            "patch",
            8,
            lambda c, o: self._calc(c, o.get_mutable_value()),
            prerequisites_of_calc={self.all_input_ports_ticket()},
        )
        for name, cells in (
            ("p_contact_W", slice(0, 3)),
            ("contact_area", slice(3, 4)),
            ("contact_force_W", slice(4, 7)),
            ("contact_normal_force", slice(7, 8)),
        ):
            self.DeclareVectorOutputPort(
                name,
                cells.stop - cells.start,
                lambda c, o, cells=cells: o.SetFromVector(self._cache.Eval(c)[cells]),
                prerequisites_of_calc=ticket,
            )

    def _sign_on_roller(self, surface) -> float:
        """+1 if the roller is body A of the contact (F_Ac_W acts on it), −1 if it is B,
        0 if the contact is not a roller–part one."""
        m, n = int(surface.id_M().get_value()), int(surface.id_N().get_value())
        if not self._roller:
            return 1.0
        if m in self._roller and (not self._part or n in self._part):
            return 1.0
        if n in self._roller and (not self._part or m in self._part):
            return -1.0
        return 0.0

    def _calc_cache(self, context: Context, value: AbstractValue) -> None:
        self._calc(context, value.get_mutable_value())

    def _calc(self, context: Context, out: np.ndarray) -> None:
        """The packed patch into `out` (8)."""
        results = self._results.Eval(context)
        own_normal = not self._normal.HasValue(context)
        if own_normal or results.num_hydroelastic_contacts() != 1:
            self._calc_general(context, results, out, own_normal)
            return
        # The usual case, one contact (the roller on the part), on floats: what
        # _calc_general computes (to rounding) without a dozen small numpy calls.
        info = results.hydroelastic_contact_info(0)
        surface = info.contact_surface()
        sign = self._sign_on_roller(surface)
        if sign == 0.0:
            self._calc_general(context, results, out, own_normal)
            return
        fx, fy, fz = (sign * v for v in info.F_Ac_W().translational().tolist())
        # A contact surface has a positive area: its centroid is the patch (the general
        # path's force weight, or area weight at zero force, of one surface).
        out[0:3] = surface.centroid()
        out[3] = surface.total_area()
        out[4:7] = (fx, fy, fz)
        nx, ny, nz = self._normal.Eval(context).tolist()
        out[7] = nx * fx + ny * fy + nz * fz

    def _calc_general(self, context: Context, results, out, own_normal: bool) -> None:
        """Any number of contacts; the part's normal from the surfaces when unconnected."""
        total, weighted, area = 0.0, np.zeros(3), 0.0
        F_W = np.zeros(3)
        normal_sum = np.zeros(3)
        for i in range(results.num_hydroelastic_contacts()):
            info = results.hydroelastic_contact_info(i)
            surface = info.contact_surface()
            sign = self._sign_on_roller(surface)
            if sign == 0.0:
                continue
            f_vec = sign * np.asarray(info.F_Ac_W().translational())
            F_W += f_vec
            f = float(np.linalg.norm(f_vec))
            a = surface.total_area()
            w = f if f > 0 else a  # a just-touching patch has f = 0
            weighted += w * surface.centroid()
            total += w
            area += a
            if own_normal:
                # Face normals point out of N into M; the part's outward normal points into
                # the roller.
                s_n = 1.0 if sign > 0 else -1.0
                for k in range(surface.num_faces()):
                    normal_sum += s_n * surface.area(k) * surface.face_normal(k)
        out[0:3] = weighted / total if total > 0 else self._p_WC.Eval(context)
        out[3] = area
        out[4:7] = F_W
        if own_normal:
            norm = np.linalg.norm(normal_sum)
            n_W = normal_sum / norm if norm > 0 else np.zeros(3)
        else:
            n_W = np.asarray(self._normal.Eval(context))
        out[7] = float(n_W @ F_W)
