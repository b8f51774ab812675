"""Section II.A: the kinematics of the controlled point (Eq. 1), the desired point (Eq. 2-3), the errors (Eq. 4-8)."""

import sympy as sp

from toolkit.proof import Proof
from toolkit.symbolic.formation import DEFAULT_CONVENTION, Convention, body_frame_errors, desired_point
from toolkit.symbolic.kinematics import point_velocity, robot_trajectory
from toolkit.symbolic.variables import follower_variables, t

proof = Proof("Kinematics and formation geometry", "Paper, Section II.A, Eq. (1)-(8)")
v = follower_variables()
pf = proof
pf.parameters(v.c)
pf.inputs(v.v_l, v.omega_l, v.v_f, v.omega_f)

pf.text("""
A robot's pose $(x, y, \\theta)$ is taken at a point a distance $c$ ahead of the centre of the rear axle. The axle
centre $(x_a, y_a)$ moves as a unicycle, $\\dot x_a = v\\cos\\theta$, $\\dot y_a = v\\sin\\theta$, $\\dot\\theta =
\\omega$. Eq. (1) follows by differentiating $x = x_a + c\\cos\\theta$, $y = y_a + c\\sin\\theta$.
""")
xa, ya, th = (sp.Function(n, real=True)(t) for n in ("x_a", "y_a", "theta"))
pf.inputs(xa, ya, th)
unicycle = {xa.diff(t): v.v_f * sp.cos(th), ya.diff(t): v.v_f * sp.sin(th), th.diff(t): v.omega_f}
derived_1 = sp.Matrix([xa + v.c * sp.cos(th), ya + v.c * sp.sin(th), th]).diff(t).subs(unicycle)
printed_1 = sp.Matrix([v.v_f * sp.cos(th) - v.c * v.omega_f * sp.sin(th),
                       v.v_f * sp.sin(th) + v.c * v.omega_f * sp.cos(th), v.omega_f])
pf.printed("(1)", printed_1, derived_1, label="Kinematics of the point ahead of the axle",
           as_printed=r"\begin{cases} \dot{x} = v \cos \theta - c\omega \sin \theta \\ "
                      r"\dot{y} = v \sin \theta + c\omega \cos \theta. \end{cases} \qquad \dot{\theta} = \omega",
           notation={v.v_f: "v", v.omega_f: r"\omega"})
pf.identity("toolkit's Eq. (1) is the derived kinematics", sp.Matrix(point_velocity(th, v.v_f, v.omega_f, v.c)),
            derived_1)

pf.text("""
**The desired point (Eq. 2-3).** Eq. (2) prints the follower's desired point from the *follower's own* position,
$x^d_{fi} = x_{fi} - c\\cos\\theta_{fi} + l^d\\cos\\beta$, which would make the desired point move with the follower
itself; Eq. (3) measures $l$ from $(x_l + c\\cos\\theta_l, y_l + c\\sin\\theta_l)$, a point a further $c$ ahead of the
leader's controlled point. The toolkit states the choice as a convention: $l$ is measured from
$(x_l + s\\,c\\cos\\theta_l,\\ y_l + s\\,c\\sin\\theta_l)$ with $s = -1$ (the leader's axle centre: Eq. (2) with the
subscript $fi$ read as $l$), $s = 0$ (the leader's controlled point) or $s = +1$ (Eq. (3) taken literally).
`derivations/02_error_dynamics.py` shows that only $s = -1$ reproduces the paper's error dynamics, so it is the
default (`Convention.LEADER_AXLE_CENTRE`).
""")
leader = robot_trajectory("l", v.v_l, v.omega_l)
follower = robot_trajectory("f", v.v_f, v.omega_f)
l_t, alpha_t = sp.Function("l", real=True)(t), sp.Function("alpha", real=True)(t)
pf.inputs(*leader.pose, *follower.pose, l_t, alpha_t)
beta = alpha_t + leader.theta
pf.notation({follower.x: "x_{fi}", follower.y: "y_{fi}", follower.theta: r"\theta_{fi}", l_t: "l^d_{fi}",
             alpha_t: r"\alpha^d_{fi}", beta: r"\beta_{fi}"})
pf.example_ranges({follower.x: (-500, 500), follower.y: (-500, 500), leader.x: (-500, 500),
                   leader.y: (-500, 500), l_t: (100, 500), v.c: (10, 200)})  # a formation in mm
printed_2 = sp.Matrix([follower.x - v.c * sp.cos(follower.theta) + l_t * sp.cos(beta),
                       follower.y - v.c * sp.sin(follower.theta) + l_t * sp.sin(beta)])
derived_2 = sp.Matrix(desired_point(leader, l_t, alpha_t, v.c, DEFAULT_CONVENTION))
corrected_2 = sp.Matrix([leader.x - v.c * sp.cos(leader.theta) + l_t * sp.cos(beta),
                         leader.y - v.c * sp.sin(leader.theta) + l_t * sp.sin(beta)])
pf.printed("(2)", printed_2, derived_2, correction=corrected_2,
           as_printed=r"p_{fi}^d = [x_{fi}^d, y_{fi}^d, \theta_{fi}^d]^T = \begin{bmatrix} x_{fi} - c\cos\theta_{fi} "
                      r"+ l_{fi}^d \cos\beta_{fi} \\ y_{fi} - c\sin\theta_{fi} + l_{fi}^d \sin\beta_{fi} \\ "
                      r"\theta_{fi}^d \end{bmatrix}, \beta_{fi} = \alpha_{fi}^d + \theta_l",
           note="subscript: the desired point is built from the leader's pose, x_fi -> x_l, theta_fi -> theta_l "
                "(the first two rows are checked; the third, theta_fi^d, is the definition of the desired heading)")

pf.text("""
Eq. (3) gives the relative position of the follower with respect to the point $l$ is measured from. At zero error
(the follower on its desired point) it must equal $l^d(\\cos\\beta, \\sin\\beta)$. Under the paper's own error
dynamics (convention $s=-1$) the point is the axle centre, $x_l - c\\cos\\theta_l$, not $x_l + c\\cos\\theta_l$.
""")
on_target = {follower.x: derived_2[0], follower.y: derived_2[1]}
printed_3 = sp.Matrix([follower.x - leader.x - v.c * sp.cos(leader.theta),
                       follower.y - leader.y - v.c * sp.sin(leader.theta)]).subs(on_target)
corrected_3 = sp.Matrix([follower.x - leader.x + v.c * sp.cos(leader.theta),
                         follower.y - leader.y + v.c * sp.sin(leader.theta)]).subs(on_target)
pf.printed("(3)", printed_3, sp.Matrix([l_t * sp.cos(beta), l_t * sp.sin(beta)]), correction=corrected_3,
           as_printed=r"l_{fi} = \begin{bmatrix} l_{fi_x} \\ l_{fi_y} \end{bmatrix} = \begin{bmatrix} x_{fi} - x_l "
                      r"- c\cos\theta_l \\ y_{fi} - y_l - c\sin\theta_l \end{bmatrix}",
           note="sign: under the convention that reproduces Eq. (12), l is measured from x_l - c cos(theta_l). "
                "The check evaluates the printed right-hand side at zero error (x_fi, y_fi on the desired point "
                "of Eq. (2) built from the leader's axle centre), where it must equal l^d_fi (cos beta_fi, "
                "sin beta_fi): that is why the transcription shows -2c cos(theta_l) and not the paper's layout",
           reading="taken literally, Eq. (3) measures l from x_l + c cos(theta_l), ahead of the leader's point "
                   "(convention s = +1, verified as a claim of its own); the paper's error dynamics, Eq. (12), need "
                   "the axle centre (s = -1): the two equations read l from different points")
pf.identity("Eq. (3) literally is convention s = +1 (relative vector at zero error)",
            sp.Matrix([follower.x - leader.x - v.c * sp.cos(leader.theta),
                       follower.y - leader.y - v.c * sp.sin(leader.theta)]).subs(
                {follower.x: desired_point(leader, l_t, alpha_t, v.c, Convention.AHEAD_OF_LEADER_POINT)[0],
                 follower.y: desired_point(leader, l_t, alpha_t, v.c, Convention.AHEAD_OF_LEADER_POINT)[1]}),
            sp.Matrix([l_t * sp.cos(beta), l_t * sp.sin(beta)]))

pf.text("**Body-frame errors (Eq. 4-7).** Eq. (7) is Eq. (6) multiplied out.")
xd, yd, thd = (sp.Function(n, real=True)(t) for n in ("x^d", "y^d", "theta^d"))
pf.inputs(xd, yd, thd)
rot = sp.Matrix([[sp.cos(follower.theta), sp.sin(follower.theta), 0],
                 [-sp.sin(follower.theta), sp.cos(follower.theta), 0], [0, 0, 1]])
e_world = sp.Matrix([xd - follower.x, yd - follower.y, thd - follower.theta])  # Eq. (4)-(5)
printed_7 = sp.Matrix([
    sp.cos(follower.theta) * (xd - follower.x) + sp.sin(follower.theta) * (yd - follower.y),
    -sp.sin(follower.theta) * (xd - follower.x) + sp.cos(follower.theta) * (yd - follower.y),
    thd - follower.theta])
pf.printed("(7)", printed_7, rot * e_world, label="Eq. (7) is Eq. (6) expanded",
           as_printed=r"\begin{bmatrix} \hat{e}_{fi_x} \\ \hat{e}_{fi_y} \\ \hat{e}_{fi_\theta} \end{bmatrix} = "
                      r"\begin{bmatrix} \cos\theta_{fi}(x_{fi}^d - x_{fi}) + \sin\theta_{fi}(y_{fi}^d - y_{fi}) \\ "
                      r"-\sin\theta_{fi}(x_{fi}^d - x_{fi}) + \cos\theta_{fi}(y_{fi}^d - y_{fi}) \\ "
                      r"\theta_{fi}^d - \theta_{fi} \end{bmatrix}")
pf.identity("toolkit's body-frame errors are Eq. (6)", sp.Matrix(body_frame_errors(follower, xd, yd, thd)),
            rot * e_world)

pf.text("""
**Eq. (8)** differentiates the first two rows of Eq. (7) with $\\dot\\theta_{fi} = \\omega_{fi}$, for any desired
trajectory.
""")
body = sp.Matrix(body_frame_errors(follower, xd, yd, thd))
derived_8 = body[:2, 0].diff(t).subs(follower.theta.diff(t), v.omega_f)
c_, s_ = sp.cos(follower.theta), sp.sin(follower.theta)
dxe, dye = xd - follower.x, yd - follower.y
ddx, ddy = xd.diff(t) - follower.x.diff(t), yd.diff(t) - follower.y.diff(t)
printed_8 = sp.Matrix([
    v.omega_f * (-s_ * dxe + c_ * dye) + c_ * ddx + s_ * ddy,
    -v.omega_f * (c_ * dxe + s_ * dye) - s_ * ddx + c_ * ddy,
])
pf.printed("(8)", printed_8, derived_8, label="Time derivative of the body-frame position errors",
           as_printed=r"\begin{bmatrix} \dot{\hat{e}}_{fi_x} \\ \dot{\hat{e}}_{fi_y} \end{bmatrix} = "
                      r"\begin{bmatrix} \omega_{fi}\{-\sin\theta_{fi}(x_{fi}^d - x_{fi}) + "
                      r"\cos\theta_{fi}(y_{fi}^d - y_{fi})\} + \\ \cos\theta_{fi}(\dot{x}_{fi}^d - "
                      r"\dot{x}_{fi}) + \sin\theta_{fi}(\dot{y}_{fi}^d - \dot{y}_{fi}); \\ "
                      r"-\omega_{fi}\{\cos\theta_{fi}(x_{fi}^d - x_{fi}) + \sin\theta_{fi}(y_{fi}^d - "
                      r"y_{fi})\} - \\ \sin\theta_{fi}(\dot{x}_{fi}^d - \dot{x}_{fi}) + "
                      r"\cos\theta_{fi}(\dot{y}_{fi}^d - \dot{y}_{fi}); \end{bmatrix}")
