//! A map's free space: every polygon's boundary as a dark outline, its holes (obstacles) filled
//! grey, in world coordinates.

use super::frame::{Bounds, Frame};
use super::layer::{depth, Layer, LegendItem, LegendSection, Swatch};
use super::palette::{INK, OBSTACLE};
use super::svg::{points, Element, Svg};
use crate::geometry::FreeSpace;

/// One polygon of a map as drawn, in world coordinates (m).
#[derive(Debug, Clone, PartialEq)]
pub struct MapPolygon {
    pub boundary: Vec<[f64; 2]>,
    pub holes: Vec<Vec<[f64; 2]>>,
}

/// The boundary and holes of a free space.
#[derive(Debug, Clone, PartialEq)]
pub struct MapLayer {
    polygons: Vec<MapPolygon>,
}

impl MapLayer {
    /// The rings of `space`, moved back from its local coordinates to the world's.
    pub fn new(space: &FreeSpace) -> Self {
        let o = space.origin();
        let world = |ring: &Vec<crate::geometry::P2>| -> Vec<[f64; 2]> {
            ring.iter().map(|p| [p.x + o.x, p.y + o.y]).collect()
        };
        let polygons = space
            .polygons()
            .iter()
            .filter_map(|rings| {
                let (boundary, holes) = rings.split_first()?;
                Some(MapPolygon {
                    boundary: world(boundary),
                    holes: holes.iter().map(world).collect(),
                })
            })
            .collect();
        MapLayer { polygons }
    }

    pub fn polygons(&self) -> &[MapPolygon] {
        &self.polygons
    }

    fn holes(&self) -> usize {
        self.polygons.iter().map(|p| p.holes.len()).sum()
    }
}

impl Layer for MapLayer {
    fn bounds(&self) -> Bounds {
        Bounds::of(
            self.polygons
                .iter()
                .flat_map(|p| p.boundary.iter().copied()),
        )
    }

    fn draw(&self, frame: &Frame, svg: &mut Svg) {
        let px = |ring: &[[f64; 2]]| -> Vec<(f64, f64)> {
            ring.iter().map(|&p| frame.point(p)).collect()
        };
        svg.open(Element::new("g").attr("id", "map"));
        for (i, polygon) in self.polygons.iter().enumerate() {
            for (h, hole) in polygon.holes.iter().enumerate() {
                svg.empty(
                    Element::new("polygon")
                        .attr("class", "map-hole")
                        .attr("id", format!("hole-{i}-{h}"))
                        .attr("points", points(&px(hole)))
                        .attr("fill", OBSTACLE)
                        .attr("stroke", INK)
                        .attr("stroke-width", "1")
                        .attr("stroke-linejoin", "round"),
                );
            }
            svg.empty(
                Element::new("polygon")
                    .attr("class", "map-boundary")
                    .attr("id", format!("boundary-{i}"))
                    .attr("points", points(&px(&polygon.boundary)))
                    .attr("fill", "none")
                    .attr("stroke", INK)
                    .attr("stroke-width", "2.5")
                    .attr("stroke-linejoin", "round"),
            );
        }
        svg.close();
    }

    fn legend(&self) -> Option<LegendSection> {
        let holes = self.holes();
        let mut items = vec![LegendItem::new(
            Swatch::Line {
                colour: INK.to_string(),
                width: 2.5,
                dashed: false,
            },
            "boundary",
        )];
        if holes > 0 {
            items.push(LegendItem::new(
                Swatch::Filled {
                    colour: OBSTACLE.to_string(),
                },
                format!("{holes} obstacle{}", if holes == 1 { "" } else { "s" }),
            ));
        }
        Some(LegendSection {
            title: "Map".to_string(),
            items,
        })
    }

    /// Over the cells' light fills, so that the walls stay crisp; cells never enter holes.
    fn depth(&self) -> i32 {
        depth::MAP
    }
}
