//! Command-line values shared by `sick-sim` and `pileposed run --sim`.

use crate::scene::Scoop;

fn numbers(s: &str, what: &str, min: usize, max: usize) -> Result<Vec<f64>, String> {
    let v: Vec<f64> = s
        .split(',')
        .map(|p| p.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|e| format!("{what} {s:?}: {e}"))?;
    if v.len() < min || v.len() > max || v.iter().any(|x| !x.is_finite()) {
        return Err(format!("{what} {s:?}: expected {min} to {max} numbers"));
    }
    Ok(v)
}

/// `FROM,TO[,SPEED]`: an approach from FROM m to TO m before the pile's foot at SPEED m/s (1).
pub fn parse_approach(s: &str) -> Result<(f64, f64, f64), String> {
    let v = numbers(s, "--approach", 2, 3)?;
    let speed = v.get(2).copied().unwrap_or(1.0);
    if !(v[0] > v[1] && v[1] >= 0.0 && speed > 0.0) {
        return Err(format!(
            "--approach {s:?}: FROM must be beyond TO, TO not negative, SPEED positive"
        ));
    }
    Ok((v[0], v[1], speed))
}

/// `X,Y,Z[,YAW]`: the scene's origin in the world the published poses are in, and its turn
/// (degrees): a site in UTM coordinates, say `512345.6,6543210.9,120,30`.
pub fn parse_site(s: &str) -> Result<crate::scanner::SiteFrame, String> {
    let v = numbers(s, "--site", 3, 4)?;
    Ok(crate::scanner::SiteFrame {
        offset: [v[0], v[1], v[2]],
        yaw_deg: v.get(3).copied().unwrap_or(0.0),
    })
}

/// `T,X,Y,HEADING[,WIDTH,DEPTH]`: at sim second T a bucket WIDTH wide (2.5) takes DEPTH (1.5) out
/// of the pile, entering at (X, Y) heading HEADING degrees.
pub fn parse_scoop(s: &str) -> Result<Scoop, String> {
    let v = numbers(s, "--scoop", 4, 6)?;
    let scoop = Scoop {
        at_s: v[0],
        center: [v[1], v[2]],
        heading_deg: v[3],
        width: v.get(4).copied().unwrap_or(2.5),
        depth: v.get(5).copied().unwrap_or(1.5),
        behind: 1.0,
    };
    if !(scoop.width > 0.0 && scoop.depth > 0.0) {
        return Err(format!("--scoop {s:?}: WIDTH and DEPTH must be positive"));
    }
    Ok(scoop)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_parse_and_bad_ones_say_why() {
        assert_eq!(parse_approach("20,6").unwrap(), (20.0, 6.0, 1.0));
        assert_eq!(parse_approach("20, 6, 0.5").unwrap(), (20.0, 6.0, 0.5));
        assert!(parse_approach("6,20").unwrap_err().contains("beyond"));
        assert!(parse_approach("x,1").is_err());
        let site = parse_site("512345.6, 6543210.9, 120, 30").unwrap();
        assert_eq!(
            (site.offset, site.yaw_deg),
            ([512_345.6, 6_543_210.9, 120.0], 30.0)
        );
        assert_eq!(parse_site("1,2,3").unwrap().yaw_deg, 0.0);
        assert!(parse_site("1,2").unwrap_err().contains("3 to 4 numbers"));
        let s = parse_scoop("12,8,2.2,0").unwrap();
        assert_eq!(
            (s.at_s, s.center, s.width, s.depth),
            (12.0, [8.0, 2.2], 2.5, 1.5)
        );
        assert!(parse_scoop("1,2,3").is_err());
    }
}
