//! The 24 BAP groups and their members in coding order.
//!
//! Membership and counts: `spec/MPEG4_BODY.md` §2.5 (visage `bap_mask_index`/`baps_in_group`,
//! `{3,4,4,6,6,5,5,7,7,12,15,18,18,12,16,16,13,13,6,22,22,22,22,22}`). Coding order within a
//! group is ascending BAP index (DECISIONS §9, *Coding order*). Group names are descriptive
//! (MPEG4_BODY §2.5 marks them as inferred); the paper's 19 groups are groups 1–19.

use crate::bap::BapId;

/// Number of BAP groups (MPEG4_BODY §2.5).
pub const NUM_GROUPS: usize = 24;

/// One BAP group.
#[derive(Debug, PartialEq, Eq)]
pub struct BapGroup {
    /// 1-based group number.
    pub number: u8,
    /// Descriptive name.
    pub name: &'static str,
    /// Members in coding order (ascending index).
    pub members: &'static [BapId],
}

impl BapGroup {
    /// 0-based position in [`GROUPS`].
    pub fn slot(&self) -> usize {
        self.number as usize - 1
    }
}

const fn b(i: u16) -> BapId {
    BapId::from_zero_based(i as usize - 1)
}

/// The 24 groups, in coding order.
pub static GROUPS: [BapGroup; NUM_GROUPS] = [
    BapGroup {
        number: 1,
        name: "Pelvis",
        members: &[b(1), b(2), b(3)],
    },
    BapGroup {
        number: 2,
        name: "Left leg 1",
        members: &[b(4), b(6), b(10), b(14)],
    },
    BapGroup {
        number: 3,
        name: "Right leg 1",
        members: &[b(5), b(7), b(11), b(15)],
    },
    BapGroup {
        number: 4,
        name: "Left leg 2",
        members: &[b(8), b(12), b(16), b(18), b(20), b(22)],
    },
    BapGroup {
        number: 5,
        name: "Right leg 2",
        members: &[b(9), b(13), b(17), b(19), b(21), b(23)],
    },
    BapGroup {
        number: 6,
        name: "Left arm 1",
        members: &[b(32), b(34), b(36), b(38), b(42)],
    },
    BapGroup {
        number: 7,
        name: "Right arm 1",
        members: &[b(33), b(35), b(37), b(39), b(43)],
    },
    BapGroup {
        number: 8,
        name: "Left arm 2",
        members: &[b(24), b(26), b(28), b(30), b(40), b(44), b(46)],
    },
    BapGroup {
        number: 9,
        name: "Right arm 2",
        members: &[b(25), b(27), b(29), b(31), b(41), b(45), b(47)],
    },
    BapGroup {
        number: 10,
        name: "Spine 1",
        members: &[
            b(48),
            b(49),
            b(50),
            b(60),
            b(61),
            b(62),
            b(87),
            b(88),
            b(89),
            b(114),
            b(115),
            b(116),
        ],
    },
    BapGroup {
        number: 11,
        name: "Spine 2",
        members: &[
            b(54),
            b(55),
            b(56),
            b(72),
            b(73),
            b(74),
            b(99),
            b(100),
            b(101),
            b(108),
            b(109),
            b(110),
            b(120),
            b(121),
            b(122),
        ],
    },
    BapGroup {
        number: 12,
        name: "Spine 3",
        members: &[
            b(57),
            b(58),
            b(59),
            b(66),
            b(67),
            b(68),
            b(81),
            b(82),
            b(83),
            b(93),
            b(94),
            b(95),
            b(105),
            b(106),
            b(107),
            b(117),
            b(118),
            b(119),
        ],
    },
    BapGroup {
        number: 13,
        name: "Spine 4",
        members: &[
            b(63),
            b(64),
            b(65),
            b(69),
            b(70),
            b(71),
            b(75),
            b(76),
            b(77),
            b(90),
            b(91),
            b(92),
            b(102),
            b(103),
            b(104),
            b(111),
            b(112),
            b(113),
        ],
    },
    BapGroup {
        number: 14,
        name: "Spine 5",
        members: &[
            b(51),
            b(52),
            b(53),
            b(78),
            b(79),
            b(80),
            b(84),
            b(85),
            b(86),
            b(96),
            b(97),
            b(98),
        ],
    },
    BapGroup {
        number: 15,
        name: "Left hand 1",
        members: &[
            b(125),
            b(131),
            b(133),
            b(137),
            b(143),
            b(145),
            b(149),
            b(155),
            b(157),
            b(161),
            b(167),
            b(169),
            b(171),
            b(173),
            b(177),
            b(179),
        ],
    },
    BapGroup {
        number: 16,
        name: "Right hand 1",
        members: &[
            b(126),
            b(132),
            b(134),
            b(138),
            b(144),
            b(146),
            b(150),
            b(156),
            b(158),
            b(162),
            b(168),
            b(170),
            b(172),
            b(174),
            b(178),
            b(180),
        ],
    },
    BapGroup {
        number: 17,
        name: "Left hand 2",
        members: &[
            b(123),
            b(127),
            b(129),
            b(135),
            b(139),
            b(141),
            b(147),
            b(151),
            b(153),
            b(159),
            b(163),
            b(165),
            b(175),
        ],
    },
    BapGroup {
        number: 18,
        name: "Right hand 2",
        members: &[
            b(124),
            b(128),
            b(130),
            b(136),
            b(140),
            b(142),
            b(148),
            b(152),
            b(154),
            b(160),
            b(164),
            b(166),
            b(176),
        ],
    },
    BapGroup {
        number: 19,
        name: "Global positioning",
        members: &[b(181), b(182), b(183), b(184), b(185), b(186)],
    },
    BapGroup {
        number: 20,
        name: "Extension BAPs 1",
        members: &[
            b(187),
            b(188),
            b(189),
            b(190),
            b(191),
            b(192),
            b(193),
            b(194),
            b(195),
            b(196),
            b(197),
            b(198),
            b(199),
            b(200),
            b(201),
            b(202),
            b(203),
            b(204),
            b(205),
            b(206),
            b(207),
            b(208),
        ],
    },
    BapGroup {
        number: 21,
        name: "Extension BAPs 2",
        members: &[
            b(209),
            b(210),
            b(211),
            b(212),
            b(213),
            b(214),
            b(215),
            b(216),
            b(217),
            b(218),
            b(219),
            b(220),
            b(221),
            b(222),
            b(223),
            b(224),
            b(225),
            b(226),
            b(227),
            b(228),
            b(229),
            b(230),
        ],
    },
    BapGroup {
        number: 22,
        name: "Extension BAPs 3",
        members: &[
            b(231),
            b(232),
            b(233),
            b(234),
            b(235),
            b(236),
            b(237),
            b(238),
            b(239),
            b(240),
            b(241),
            b(242),
            b(243),
            b(244),
            b(245),
            b(246),
            b(247),
            b(248),
            b(249),
            b(250),
            b(251),
            b(252),
        ],
    },
    BapGroup {
        number: 23,
        name: "Extension BAPs 4",
        members: &[
            b(253),
            b(254),
            b(255),
            b(256),
            b(257),
            b(258),
            b(259),
            b(260),
            b(261),
            b(262),
            b(263),
            b(264),
            b(265),
            b(266),
            b(267),
            b(268),
            b(269),
            b(270),
            b(271),
            b(272),
            b(273),
            b(274),
        ],
    },
    BapGroup {
        number: 24,
        name: "Extension BAPs 5",
        members: &[
            b(275),
            b(276),
            b(277),
            b(278),
            b(279),
            b(280),
            b(281),
            b(282),
            b(283),
            b(284),
            b(285),
            b(286),
            b(287),
            b(288),
            b(289),
            b(290),
            b(291),
            b(292),
            b(293),
            b(294),
            b(295),
            b(296),
        ],
    },
];

/// A set of BAP groups, bit `g-1` for group `g`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct GroupMask(pub u32);

impl GroupMask {
    /// All 24 groups.
    pub const ALL: GroupMask = GroupMask((1 << NUM_GROUPS) - 1);
    /// No group.
    pub const NONE: GroupMask = GroupMask(0);

    /// Whether group `number` (1-based) is in the set.
    pub fn contains(self, number: u8) -> bool {
        (1..=NUM_GROUPS as u8).contains(&number) && self.0 & (1 << (number - 1)) != 0
    }

    /// Adds group `number` (1-based); ignores numbers outside 1..=24.
    pub fn insert(&mut self, number: u8) {
        if (1..=NUM_GROUPS as u8).contains(&number) {
            self.0 |= 1 << (number - 1);
        }
    }

    /// The groups in the set, in coding order.
    pub fn iter(self) -> impl Iterator<Item = &'static BapGroup> {
        GROUPS.iter().filter(move |g| self.contains(g.number))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bap::NUM_BAPS;

    #[test]
    fn counts_match_the_spec() {
        let counts: Vec<usize> = GROUPS.iter().map(|g| g.members.len()).collect();
        assert_eq!(
            counts,
            [
                3, 4, 4, 6, 6, 5, 5, 7, 7, 12, 15, 18, 18, 12, 16, 16, 13, 13, 6, 22, 22, 22, 22,
                22
            ]
        );
        assert_eq!(counts.iter().sum::<usize>(), NUM_BAPS);
    }

    #[test]
    fn every_bap_in_exactly_its_group() {
        let mut seen = [0u8; NUM_BAPS];
        for g in &GROUPS {
            assert!(
                g.members.windows(2).all(|w| w[0] < w[1]),
                "group {} order",
                g.number
            );
            for m in g.members {
                assert_eq!(m.info().group, g.number);
                seen[m.slot()] += 1;
            }
        }
        assert!(seen.iter().all(|&n| n == 1));
    }

    #[test]
    fn spec_examples() {
        // MPEG4_BODY §2.5: group 2 = 4, 6, 10, 14; group 8 = 24 26 28 30 40 44 46.
        let ids = |g: usize| {
            GROUPS[g]
                .members
                .iter()
                .map(|b| b.index())
                .collect::<Vec<_>>()
        };
        assert_eq!(ids(1), [4, 6, 10, 14]);
        assert_eq!(ids(7), [24, 26, 28, 30, 40, 44, 46]);
        assert_eq!(ids(18), [181, 182, 183, 184, 185, 186]);
    }
}
