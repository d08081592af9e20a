//! The mechanism file of the N-link pendulum (`lagrangen model pendulum`),
//! written as an ordinary mechanism file, for tests and benchmarks.
//!
//! [`n_link_pendulum`] is the classic benchmark of symbolic multibody tools
//! (PyDy's n-link pendulum): N uniform rods on revolute joints, optionally
//! hanging from a cart on a horizontal rail.

use std::fmt::Write;

/// A number of links outside 1..=64.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
#[error("--links must be between 1 and 64, got {links}")]
pub struct PendulumError {
    /// The number asked for.
    pub links: usize,
}

/// The mechanism file (TOML text) of a planar pendulum of `links` uniform
/// rods, angles absolute from the downward vertical, y up, gravity along −y.
/// Rod i has mass `m<i>` = 1 kg, length `l<i>` = 1 m, CG at its midpoint and
/// J = m·l²/12. Without a cart a torque `tau1` acts on rod 1; with a cart
/// (mass `mc`, coordinate `s` on the rail) a force `f` pushes the cart and
/// the rods hang from it. The file's `[[drawing]]` draws the rods and the cart.
pub fn n_link_pendulum(links: usize, cart: bool) -> Result<String, PendulumError> {
    if !(1..=64).contains(&links) {
        return Err(PendulumError { links });
    }
    let mut s = String::new();
    let name = if cart { format!("pendulum_cart_{links}") } else { format!("pendulum_{links}") };
    let _ = writeln!(s, "# Planar {links}-link pendulum of uniform rods{}, written by `lagrangen model pendulum`.", if cart { " on a cart" } else { "" });
    let _ = writeln!(s, "# Angles are absolute, from the downward vertical; y up, gravity along -y;");
    let _ = writeln!(s, "# each rod has its CG at its midpoint and J = m*l^2/12 about it.");
    let _ = writeln!(s, "name = \"{name}\"");
    let _ = writeln!(s, "description = \"{links}-link pendulum{}\"\n", if cart { " on a cart" } else { "" });
    if cart {
        let _ = writeln!(s, "[[coordinate]]\nname = \"s\"\nunit = \"m\"\ndescription = \"cart position on the rail\"\nrange = [\"-1\", \"1\"]\n");
    }
    for i in 1..=links {
        let _ = writeln!(s, "[[coordinate]]\nname = \"theta{i}\"\nunit = \"rad\"\ndescription = \"angle of rod {i} from the downward vertical\"\n");
    }
    if cart {
        let _ = writeln!(s, "[[parameter]]\nname = \"mc\"\nvalue = 1.0\nunit = \"kg\"\npositive = true\ndescription = \"cart mass\"\n");
    }
    for i in 1..=links {
        let _ = writeln!(s, "[[parameter]]\nname = \"m{i}\"\nvalue = 1.0\nunit = \"kg\"\npositive = true\ndescription = \"mass of rod {i}\"\n");
        let _ = writeln!(s, "[[parameter]]\nname = \"l{i}\"\nvalue = 1.0\nunit = \"m\"\npositive = true\ndescription = \"length of rod {i}\"\n");
    }
    let _ = writeln!(s, "[[parameter]]\nname = \"g\"\nvalue = 9.81\nunit = \"m/s^2\"\ndescription = \"gravitational acceleration\"\n");
    let _ = writeln!(s, "[gravity]\nparameter = \"g\"\ndirection = [0.0, -1.0]\n");
    if cart {
        let _ = writeln!(s, "[[body]]\nname = \"cart\"\nmass = \"mc\"\nposition = [\"s\", \"0\"]\n");
    }
    // Joint positions accumulate along the chain; y terms are all negative.
    let mut px: Vec<String> = if cart { vec!["s".to_string()] } else { vec![] };
    let mut py: Vec<String> = Vec::new();
    for i in 1..=links {
        let x = px.iter().cloned().chain([format!("l{i}*sin(theta{i})/2")]).collect::<Vec<_>>().join(" + ");
        let y = format!("-{}", py.iter().cloned().chain([format!("l{i}*cos(theta{i})/2")]).collect::<Vec<_>>().join(" - "));
        let _ = writeln!(
            s,
            "[[body]]\nname = \"rod{i}\"\nmass = \"m{i}\"\ninertia = \"m{i}*l{i}^2/12\"\nposition = [\"{x}\", \"{y}\"]\nangle = \"theta{i}\"\n"
        );
        px.push(format!("l{i}*sin(theta{i})"));
        py.push(format!("l{i}*cos(theta{i})"));
    }
    if cart {
        let _ = writeln!(s, "[[input]]\nname = \"f\"\nunit = \"N\"\ndescription = \"force on the cart along the rail\"\ncoordinate = \"s\"\n");
    } else {
        let _ = writeln!(s, "[[input]]\nname = \"tau1\"\nunit = \"N*m\"\ndescription = \"torque on rod 1\"\ncoordinate = \"theta1\"\n");
    }
    let zeros = vec!["\"0\""; links + usize::from(cart)].join(", ");
    let _ = writeln!(s, "[[equilibrium]]\nname = \"down\"\nq = [{zeros}]\ndescription = \"hanging down (stable)\"");
    drawing(&mut s, links, cart);
    Ok(s)
}

/// The `[[drawing]]` of the pendulum: the rods as one polyline from the
/// pivot (the cart) through the joints to the tip, and the cart as a point.
fn drawing(s: &mut String, links: usize, cart: bool) {
    let origin = if cart { "s" } else { "0" };
    let mut points = vec![format!("[\"{origin}\", \"0\"]")];
    let (mut px, mut py): (Vec<String>, Vec<String>) = (if cart { vec!["s".into()] } else { vec![] }, vec![]);
    for i in 1..=links {
        px.push(format!("l{i}*sin(theta{i})"));
        py.push(format!("l{i}*cos(theta{i})"));
        points.push(format!("[\"{}\", \"-{}\"]", px.join(" + "), py.join(" - ")));
    }
    let _ = writeln!(s, "\n[[drawing]]\nkind = \"polyline\"\nlabel = \"rods\"\npoints = [{}]", points.join(", "));
    if cart {
        let _ = writeln!(s, "\n[[drawing]]\nkind = \"point\"\nlabel = \"cart\"\npoints = [[\"s\", \"0\"]]");
    }
}
