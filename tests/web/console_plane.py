"""The daemon's map as Python sees it (GetMap), for choosing test poses."""
from conftest import pb

FREE, COLLISION, LIMITS = 0, 1, 2


class Plane:
    def __init__(self, stub):
        m = stub.GetMap(pb.GetMapRequest(), timeout=30)
        self.m = m
        self.cells = []
        runs = list(m.cell_runs)
        for k in range(0, len(runs), 2):
            self.cells.extend([runs[k]] * runs[k + 1])
        assert len(self.cells) == m.nx * m.ny
        self.base = [getattr(m.base_pose, f"a{i}_deg") for i in range(1, 7)]

    def state(self, i, j):
        return self.cells[j * self.m.nx + i]

    def xy(self, i, j):
        return self.m.x0_deg + i * self.m.dx_deg, self.m.y0_deg + j * self.m.dy_deg

    def pose(self, x, y):
        """As the daemon's PlaneSpec::pose_at (and the page's poseAt)."""
        q = list(self.base)
        q[3], q[1] = x, y
        if self.m.a3_follows_a4:
            q[2] = 0.5 * x
        q[0] = 0.5 * q[1]
        q[4] = 0.5 * q[5]
        return q

    def cells_of(self, state):
        return [(i, j) for j in range(self.m.ny) for i in range(self.m.nx) if self.state(i, j) == state]


def angles(q):
    return pb.Angles(**{f"a{i + 1}_deg": v for i, v in enumerate(q)})
